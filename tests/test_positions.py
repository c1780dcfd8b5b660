"""Joint positions in and out: HumanML3D's layout, positions -> BVH -> positions, ``jaxstyle ik`` and stylize.

There are no HumanML3D files here: the test data are CMU clips mapped onto the SMPL joint order, sampled at 20 fps
and put into metres (tests/cmu_smpl.py).
"""

import json

import numpy as np
import pytest

from cmu_smpl import humanml3d_from_cmu
from conftest import data_dir
from jaxstyle import bvh, positions, retarget, skeleton, transfer

# HumanML3D's kinematic chains (its paramUtil.t2m_kinematic_chain): an independent statement of the SMPL tree.
T2M_CHAINS = [[0, 2, 5, 8, 11], [0, 1, 4, 7, 10], [0, 3, 6, 9, 12, 15], [9, 14, 17, 19, 21], [9, 13, 16, 18, 20]]


@pytest.fixture(scope="module")
def walk_npy(tmp_path_factory):
    """CMU 02_01 (a 2.9 s walk) as a HumanML3D file."""
    path = tmp_path_factory.mktemp("humanml3d") / "walk.npy"
    np.save(path, humanml3d_from_cmu(data_dir("cmu") / "02_01.bvh").astype(np.float32))
    return path


def test_the_smpl_tree_is_humanml3ds():
    parents = {child: chain[i] for chain in T2M_CHAINS for i, child in enumerate(chain[1:])}
    assert skeleton.SMPL_PARENTS == tuple([-1] + [parents[j] for j in range(1, 22)])
    assert positions.HUMANML3D_FPS == 20.0
    assert set(retarget.SMPL_MAP) == set(skeleton.MODEL_NAMES)


def test_a_rigid_skeleton_is_recovered_exactly_in_closed_form():
    """Positions made by FK of a known skeleton in random poses: the fitted bones have its lengths, and the closed-form
    fit (no iterations) puts every joint back."""
    rng = np.random.default_rng(0)
    parents = skeleton.SMPL_PARENTS
    offsets = rng.normal(size=(22, 3)) * 0.1
    rotations = rng.normal(size=(40, 22, 4))
    rotations /= np.linalg.norm(rotations, axis=-1, keepdims=True)
    local = np.broadcast_to(offsets, (40, 22, 3)).copy()
    local[:, 0] = rng.normal(size=(40, 3))
    from jaxstyle import kinematics
    world = kinematics.fk_positions(rotations, local, parents)
    layout = positions.humanml3d_layout()
    fitted = positions.fit_skeleton(world, layout)
    lengths = {n: np.linalg.norm(o) for n, o in zip(fitted.names, fitted.offsets)}
    np.testing.assert_allclose([lengths[n] for n in skeleton.SMPL_NAMES[1:]],
                               np.linalg.norm(offsets[1:], axis=-1), rtol=1e-9)
    fitted_offsets = {n: o for n, o in zip(fitted.names, fitted.offsets)}
    for group in ([1, 2, 3], [12, 13, 14]):  # the children of the pelvis and of spine3 keep their shape
        got = np.array([fitted_offsets[skeleton.SMPL_NAMES[j]] for j in group])
        np.testing.assert_allclose(got @ got.T, offsets[group] @ offsets[group].T, atol=1e-12)
    # the closed-form fit turns a joint with several children by Wahba's rotation with a small pull towards its
    # start (here up to a half turn away), which keeps it off by about a thousandth of a bone
    back = positions.from_motion(positions.to_motion(world, layout, steps=0), layout)
    error = np.linalg.norm(back - world, axis=-1) / np.linalg.norm(offsets, axis=-1).mean()
    assert error.mean() < 2e-3 and error.max() < 1e-2


def test_positions_bvh_positions_round_trip_on_a_cmu_clip(walk_npy, tmp_path, cli):
    out = tmp_path / "walk.bvh"
    code, stdout, stderr = cli("ik", "--positions", walk_npy, "--out", out)
    assert code == 0, stderr
    motion = bvh.read(out)
    assert motion.names == [skeleton.SMPL_NAMES[i] for i in positions._depth_first(skeleton.SMPL_PARENTS)]
    assert motion.frame_time == pytest.approx(1 / 20)
    want, layout = positions.read(walk_npy)
    back = positions.from_motion(motion, layout)
    assert back.shape == want.shape
    height = positions.height(want, layout)
    assert 1.3 < height < 1.8  # metres
    error = np.linalg.norm(back - want, axis=-1) / height
    assert error.mean() < 0.01, f"round trip off by {100 * error.mean():.2f} % of the height on average"
    assert f"{100 * error.mean():.2f} % of the skeleton's height on average" in stdout
    # the fitted bones are the positions' own lengths
    bone = np.linalg.norm(want[:, 4] - want[:, 1], axis=-1)  # left hip -> knee
    assert np.linalg.norm(motion.offsets[motion.names.index("left_knee")]) == pytest.approx(np.median(bone))


def test_ik_onto_a_reference_skeleton(walk_npy, tmp_path, cli):
    reference = data_dir("cmu") / "02_01.bvh"
    out = tmp_path / "on_cmu.bvh"
    code, stdout, stderr = cli("ik", "--positions", walk_npy, "--out", out, "--skeleton", reference)
    assert code == 0, stderr
    motion, source = bvh.read(out), bvh.read(reference)
    assert motion.names == source.names and motion.frame_time == pytest.approx(1 / 20)
    np.testing.assert_allclose(motion.offsets, source.offsets)
    # the same clip, so the model joints come back where the CMU file has them (its units, every sixth frame)
    got = retarget.model_positions(motion)
    want = retarget.model_positions(source)[::6]
    height = retarget.skeleton_height(want)
    held = positions.held(positions.humanml3d_layout())
    assert np.linalg.norm(got - want, axis=-1)[:, held].mean() / height < 0.01


def test_a_humanml3d_content_restyles_into_humanml3d(walk_npy, tmp_path, cli):
    content, layout = positions.read(walk_npy)
    out = tmp_path / "old.bvh"
    code, stdout, stderr = cli("stylize", "--content", walk_npy, "--style-label", "old", "--out", out)
    assert code == 0, stderr
    result = np.load(tmp_path / "old.positions.npy")
    assert result.shape == content.shape == (58, 22, 3)  # 2.86 s at 20 fps, as the content
    assert bvh.read(out).frame_time == pytest.approx(1 / 20)
    # metres: the restyled body is the content's size (an old person's stoop takes a little off its height)
    height = positions.height(content, layout)
    assert 0.8 * height < positions.height(result.astype(np.float64), layout) < 1.05 * height
    bones = np.linalg.norm(result[:, 18] - result[:, 16], axis=-1)  # left upper arm, kept by the fitted skeleton
    np.testing.assert_allclose(bones, np.median(np.linalg.norm(content[:, 18] - content[:, 16], axis=-1)),
                               rtol=1e-4)
    assert np.linalg.norm(result - content, axis=-1).mean() > 0.01  # restyled, not copied
    assert f"wrote {tmp_path / 'old.positions.npy'}" in stdout


def test_any_array_with_a_column_map_and_a_sidecar_frame_rate(tmp_path):
    """All 31 CMU joints in a shuffled column order, at 30 fps given by a sidecar, mapped by column."""
    motion = bvh.read(data_dir("cmu") / "02_01.bvh")
    order = np.random.default_rng(1).permutation(motion.num_joints)
    array = bvh.world_positions(motion)[::4][:, order]
    path = tmp_path / "any.npy"
    np.save(path, array)
    (tmp_path / "any.json").write_text(json.dumps({"fps": 30}))
    (tmp_path / "map.json").write_text(json.dumps(
        {n: int(np.flatnonzero(order == motion.names.index(n))[0]) for n in skeleton.MODEL_NAMES}))
    clip = transfer.load_positions_clip(path, positions.load_index_map(tmp_path / "map.json"), steps=0)
    assert clip.fps == 30 and clip.layout.kind == "mapped" and clip.motion.num_frames == len(array)
    want = retarget.model_positions(motion)[::4]
    height = retarget.skeleton_height(want)
    assert np.linalg.norm(clip.positions - want, axis=-1).mean() / height < 0.01
    back = positions.from_motion(clip.motion, clip.layout)
    assert back.shape == array.shape
    assert np.isnan(back[:, list(set(range(31)) - set(clip.layout.columns))]).all()  # joints the map leaves out
    with pytest.raises(positions.PositionsError, match="no frame rate"):
        positions.read(path.rename(tmp_path / "other.npy"), positions.load_index_map(tmp_path / "map.json"))


@pytest.mark.parametrize("array, needle", [
    (np.zeros((10, 21, 3)), "has 21 joints per frame; HumanML3D positions have 22"),
    (np.zeros((10, 22)), "holds (10, 22); joint positions are an array [frames, joints, 3]"),
    (np.zeros((1, 22, 3)), "has 1 frame(s)"),
    (np.full((4, 22, 3), np.nan), "holds NaN or inf (first at frame 0, joint 0)"),
])
def test_bad_positions_are_one_message(array, needle, tmp_path, cli):
    path = tmp_path / "bad.npy"
    np.save(path, array)
    code, _, stderr = cli("ik", "--positions", path, "--out", tmp_path / "x.bvh")
    assert code == 2 and len(stderr.strip().splitlines()) == 1 and not (tmp_path / "x.bvh").exists()
    assert stderr.startswith(f"error: {path}: {needle}")


def test_bad_maps_and_frame_rates_are_one_message(walk_npy, tmp_path, cli):
    bad = tmp_path / "map.json"
    bad.write_text(json.dumps({"Hips": 0, "Tail": 1}))
    code, _, stderr = cli("ik", "--positions", walk_npy, "--map", bad, "--out", tmp_path / "x.bvh")
    assert code == 2 and len(stderr.strip().splitlines()) == 1
    assert "Tail are not model joints" in stderr and "LeftUpLeg" in stderr
    bad.write_text(json.dumps({"Hips": "pelvis"}))
    code, _, stderr = cli("ik", "--positions", walk_npy, "--map", bad, "--out", tmp_path / "x.bvh")
    assert code == 2 and "{model joint: column}" in stderr
    code, _, stderr = cli("ik", "--positions", walk_npy, "--fps", -5, "--out", tmp_path / "x.bvh")
    assert code == 2 and stderr.strip() == "error: the frame rate -5.0: give a positive number of frames per second"
    code, _, stderr = cli("stylize", "--content", data_dir("cmu") / "02_01.bvh", "--content-fps", 20,
                          "--style-label", "old", "--out", tmp_path / "y.bvh")
    assert code == 2 and "--content-fps" in stderr
