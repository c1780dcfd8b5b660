"""The independent check's features, classifier and physical statistics, against hand-built motions."""

import numpy as np
import pytest

from jaxstyle import skeleton
from jaxstyle.evaluation import independent

FPS, T = 30.0, 30
J = skeleton.NUM_JOINTS


def _standing(frames=T) -> np.ndarray:
    """A body [frames, 21, 3] standing still: joints stacked above the origin, the feet on the floor (y = 0)."""
    p = np.zeros((frames, J, 3))
    p[:, :, 1] = np.linspace(0.0, 1.0, J)[None]
    p[:, list(skeleton.FOOT_JOINTS), 1] = 0.0
    p[:, skeleton.ROOT, 1] = 0.5
    return p


def test_a_straight_knee_bends_0_and_a_right_angle_bends_a_quarter_turn():
    hip, knee, ankle = independent._KNEES[0]
    w = np.zeros((1, 2, J, 3))
    w[0, :, hip] = (0.0, 1.0, 0.0)
    w[0, 0, ankle] = (0.0, -1.0, 0.0)
    w[0, 1, ankle] = (1.0, 0.0, 0.0)
    np.testing.assert_allclose(independent._bend(w, (hip, knee, ankle))[0], [0.0, np.pi / 2], atol=1e-12)


def test_physical_statistics_of_a_hand_built_window():
    w = _standing()
    t = np.arange(T) / FPS
    w[:, :, 0] += 0.6 * t[:, None]                     # the body moves at 0.6 heights per second ...
    w[T // 2:, :, 1] += 0.1                              # ... and floats 0.1 above its lowest point half the time
    w[:, skeleton.ROOT, 1] += 0.02 * np.sign(np.sin(2 * np.pi * t * 2 + 0.1))  # a square-wave bounce of +-0.02
    stats = independent.physical(w[None], np.ones((1, T), bool), FPS, height=1.0)
    assert stats["lift"][0] == pytest.approx(0.05)
    assert stats["speed"][0] == pytest.approx(0.6)
    root = w[:, skeleton.ROOT, 1]
    assert stats["bounce"][0] == pytest.approx(root.std())
    assert np.isnan(stats["skate"][0])  # feet moving at 0.6 heights per second are never planted


def test_skate_is_the_speed_of_a_planted_foot_that_slides():
    w = _standing(60)
    foot = skeleton.FOOT_JOINTS[0]
    w[:, foot, 0] = 0.1 * np.arange(60) / FPS        # slides at 0.1 heights per second, on the floor
    stats = independent.physical(w[None], np.ones((1, 60), bool), FPS, height=1.0)
    # the mean over the four planted foot joints: one slides at 0.1, the other three stand still
    assert stats["skate"][0] == pytest.approx(0.1 / 4, rel=1e-6)


def test_masked_frames_are_left_out():
    w = _standing()
    w[T // 2:] += (0.0, 5.0, 0.0)  # frames past the mask fly off
    mask = np.arange(T) < T // 2
    stats = independent.physical(w[None], mask[None], FPS, height=1.0)
    assert stats["lift"][0] == pytest.approx(0.0) and stats["bounce"][0] == pytest.approx(0.0)


def test_the_judge_tells_crouched_from_upright_windows():
    rng = np.random.default_rng(0)
    upright = _standing()[None] + rng.normal(0, 0.01, (20, T, J, 3))
    crouched = upright.copy()
    crouched[:, :, :, 1] *= 0.6
    windows = np.concatenate([upright, crouched])
    labels = np.repeat([3, 7], 20)
    mask = np.ones(windows.shape[:2], bool)
    judge = independent.HandJudge(windows[::2], mask[::2], labels[::2])
    np.testing.assert_array_equal(judge.predict(windows[1::2], mask[1::2]), labels[1::2])
