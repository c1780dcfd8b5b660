"""Mirror augmentation: geometry on a real clip, determinism of the draws, the config check, resume."""

import jax
import numpy as np
import pytest

from jaxstyle import bvh, retarget, skeleton
from jaxstyle.data import augment, preprocess
from jaxstyle.training import train
from test_training import _restore
from tiny import tiny_config


def test_mirror_swaps_sides_negates_x_and_keeps_bones(xia_dir):
    pos = retarget.model_positions(bvh.read(xia_dir / "proud_01_000.bvh"))
    placed = preprocess.canonical_placement(pos).apply(pos)
    m = augment.mirror(placed)
    lf, rf = skeleton.model_index("LeftFoot"), skeleton.model_index("RightFoot")
    np.testing.assert_allclose(m[:, lf], placed[:, rf] * [-1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(m[:, rf], placed[:, lf] * [-1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(m[:, skeleton.HEAD], placed[:, skeleton.HEAD] * [-1, 1, 1], atol=1e-12)
    np.testing.assert_allclose(augment.mirror(m), placed, atol=1e-12)
    # Every bone has the length of its mirror partner (left and right limbs differ slightly).
    mirror = skeleton.MIRROR
    for child, parent in skeleton.model_edges():
        np.testing.assert_allclose(np.linalg.norm(m[:, child] - m[:, parent], axis=-1),
                                   np.linalg.norm(placed[:, mirror[child]] - placed[:, mirror[parent]], axis=-1),
                                   atol=1e-9)
    # Still a forward walk facing +z, still on the floor; the input is untouched.
    assert m[-1, skeleton.ROOT, 2] > 20 and abs(preprocess.facing_yaw(m[0])) < 1e-6
    assert abs(m[:, list(skeleton.FOOT_JOINTS), 1].min()) < 1e-9
    assert not np.allclose(m, placed)


def test_mirror_pairs_are_left_right_partners():
    for j, k in enumerate(skeleton.MIRROR):
        a, b = skeleton.MODEL_NAMES[j], skeleton.MODEL_NAMES[k]
        assert skeleton.MIRROR[k] == j
        if "Left" in a:
            assert b == a.replace("Left", "Right")
        elif "Right" not in a:
            assert j == k


def test_mirror_flags_are_a_function_of_seed_and_step():
    a = augment.mirror_flags(0, 5, 1000, 0.5)
    np.testing.assert_array_equal(a, augment.mirror_flags(0, 5, 1000, 0.5))
    assert not np.array_equal(a, augment.mirror_flags(0, 6, 1000, 0.5))
    assert not np.array_equal(a, augment.mirror_flags(1, 5, 1000, 0.5))
    assert 0.45 < a.mean() < 0.55
    assert not augment.mirror_flags(0, 5, 10, 0.0).any() and augment.mirror_flags(0, 5, 10, 1.0).all()


def test_a_bad_mirror_probability_is_refused_before_any_work(tmp_path):
    with pytest.raises(ValueError, match=r"config.train.mirror must be a probability in \[0, 1\], got 1.5"):
        train(tiny_config(tmp_path / "cache", **{"train.mirror": 1.5}), tmp_path / "run")
    assert not (tmp_path / "run").exists()


def test_resume_with_mirroring_is_bit_identical(tiny_cache, tmp_path):
    cache = tiny_cache
    straight, resumed = tmp_path / "straight", tmp_path / "resumed"
    train(tiny_config(cache, **{"train.mirror": 0.5}), straight)
    train(tiny_config(cache, **{"train.mirror": 0.5, "train.num_steps": 2}), resumed)
    train(tiny_config(cache, **{"train.mirror": 0.5}), resumed)
    for x, y in zip(jax.tree.leaves(_restore(straight, 4)), jax.tree.leaves(_restore(resumed, 4))):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))
