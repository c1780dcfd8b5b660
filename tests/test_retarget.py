"""Carrying a pose onto a body of other proportions and rest pose (``retarget.repose``), against direct geometry."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from jaxstyle import retarget, skeleton

PARENTS = np.asarray(skeleton.MODEL_PARENTS)
HIPS, LEFT_HIP, RIGHT_HIP, SPINE = (skeleton.model_index(n) for n in ("Hips", "LeftUpLeg", "RightUpLeg", "Spine"))


def _rest(hips=(1.3, -1.8, 0.8)) -> np.ndarray:
    """A standing rest pose [21, 3]: each bone along a fixed direction, the hip joints at `hips` (x mirrored)."""
    rest = np.zeros((skeleton.NUM_JOINTS, 3))
    rng = np.random.default_rng(7)
    for j, parent in enumerate(PARENTS):
        if parent >= 0:
            rest[j] = rest[parent] + rng.uniform(-1, 1, 3) + (0, 2.0 if j >= SPINE else -2.0, 0)
    rest[LEFT_HIP], rest[RIGHT_HIP] = hips, (-hips[0],) + tuple(hips[1:])
    for side in ("Left", "Right"):  # the legs hang below their hip joints
        for name in ("Leg", "Foot", "ToeBase"):
            j = skeleton.model_index(side + name)
            rest[j] = rest[PARENTS[j]] + (0.0, -4.0 if name != "ToeBase" else -0.5, 0.0 if name != "ToeBase" else 1.5)
    return rest


def _pose(seed=0, frames=5):
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(frames, skeleton.NUM_JOINTS, 3))
    p[:, :, 1] += 2.0
    return p


def _bone_vectors(p):
    return p[:, 1:] - p[:, PARENTS[1:]]


def test_each_bone_keeps_its_direction_and_takes_the_target_length():
    p, rest = _pose(), _rest()
    source = retarget.body_of(p, rest)
    lengths = np.random.default_rng(1).uniform(0.5, 2.0, skeleton.NUM_JOINTS)
    lengths[0] = 0.0
    target = retarget.Body(bones=lengths, leg=2.0 * source.leg, rest=rest * 1.5)  # same rest directions
    out = retarget.repose(p, source, target)
    v, w = _bone_vectors(p), _bone_vectors(out)
    np.testing.assert_allclose(np.linalg.norm(w, axis=-1), np.broadcast_to(lengths[1:], w.shape[:2]), rtol=1e-12)
    cosine = (v * w).sum(-1) / np.linalg.norm(v, axis=-1) / np.linalg.norm(w, axis=-1)
    np.testing.assert_allclose(cosine, 1.0, rtol=1e-12)
    np.testing.assert_allclose(out[:, skeleton.ROOT, [0, 2]], 2.0 * p[:, skeleton.ROOT, [0, 2]], rtol=1e-12)
    hips = [LEFT_HIP, RIGHT_HIP]  # the body stands with its hips at twice their height
    np.testing.assert_allclose(out[:, hips, 1].mean(1), 2.0 * p[:, hips, 1].mean(1), rtol=1e-12)


def test_a_body_carried_onto_itself_and_back_is_unchanged():
    p, rest = _pose(2), _rest()
    own = retarget.body_of(p, rest)
    np.testing.assert_allclose(retarget.repose(p, own, own), p, atol=1e-12)
    other = retarget.Body(bones=own.fixed().bones * 1.7, leg=own.leg * 1.7, rest=rest)
    there = retarget.repose(p, own, other)
    np.testing.assert_allclose(retarget.repose(there, other, own), p, atol=1e-12)


def test_hip_joints_take_the_target_skeletons_placement_and_the_limbs_keep_the_pose():
    """A body with level hips (as 100STYLE's), turned and posed, carried onto one with hips below and in front of
    the root (as Xia's): the pelvis takes the target's shape in the same turn, the thighs keep their directions."""
    level, low = _rest(hips=(1.5, 0.0, 0.0)), _rest(hips=(1.3, -1.8, 0.8))
    turn = Rotation.from_euler("yxz", [70, 15, -10], degrees=True)
    pose = turn.apply(level)[None]
    pose[0, skeleton.model_index("LeftLeg")] = pose[0, LEFT_HIP] + (1.0, -3.0, 1.0)  # a thigh raised forward
    source, target = retarget.body_of(pose, level), retarget.body_of(low[None], low)
    out = retarget.repose(pose, source, target)[0]
    for hip in (LEFT_HIP, RIGHT_HIP):
        np.testing.assert_allclose(out[hip] - out[HIPS], turn.apply(low[hip] - low[HIPS]), atol=1e-9)
    knee = skeleton.model_index("LeftLeg")
    np.testing.assert_allclose(np.cross(out[knee] - out[LEFT_HIP], (1.0, -3.0, 1.0)), 0.0, atol=1e-9)
    # and back: the level hips again, to well within a percent of the body
    back = retarget.repose(out[None], target, source)[0]
    assert np.abs(back - pose[0]).max() < 1e-9 * np.ptp(level[:, 1])


def test_the_leg_is_hip_to_ankle_averaged_over_both_legs_plus_the_ankles_height_over_the_toe():
    p = np.zeros((1, skeleton.NUM_JOINTS, 3))
    for side, thigh, shin, ankle_height in (("Left", 4.0, 5.0, 0.5), ("Right", 3.0, 4.0, 1.5)):
        hip, knee, ankle, toe = (skeleton.model_index(side + n) for n in ("UpLeg", "Leg", "Foot", "ToeBase"))
        p[0, hip] = (0.0, 10.0, 0.0)
        p[0, knee] = (0.0, 10.0 - thigh, 0.0)
        p[0, ankle] = (0.0, 10.0 - thigh - shin, 0.0)
        p[0, toe] = (0.0, 10.0 - thigh - shin - ankle_height, 1.0)
    assert retarget.body_of(p, p[0]).leg == pytest.approx(8.0 + 1.0)


def test_short_bones_names_a_bone_whose_two_ends_coincide():
    p = _pose(3)
    head = skeleton.HEAD
    p[:, head] = p[:, PARENTS[head]]
    assert retarget.short_bones(retarget.body_of(p, p[0]), size=10.0) == ["Neck1-Head"]


def test_a_pose_off_the_source_bones_keeps_its_departure_and_is_unchanged_on_the_same_body():
    """A prediction on the model's body whose bones are a little off it: carried onto the model's own skeleton it
    is unchanged; onto a body twice as long, each bone doubles."""
    rest = _rest()
    body = retarget.body_of(rest[None], rest).fixed()
    prediction = _pose(4)
    np.testing.assert_allclose(retarget.repose(prediction, body, body), prediction, atol=1e-12)
    double = retarget.Body(bones=2.0 * body.bones, leg=2.0 * body.leg, rest=rest)
    np.testing.assert_allclose(_bone_vectors(retarget.repose(prediction, body, double)),
                               2.0 * _bone_vectors(prediction), atol=1e-12)


def test_a_grounded_body_carried_onto_other_hips_keeps_its_feet_on_the_floor():
    """Level hips (100STYLE's) onto hips below the root (Xia's), legs of one length: the feet stay at y = 0."""
    level, low = _rest(hips=(1.5, 0.0, 0.0)), _rest(hips=(1.3, -1.8, 0.8))
    feet = list(skeleton.FOOT_JOINTS)
    pose = level - (0.0, level[feet, 1].min(), 0.0)
    target = retarget.body_of(low[None], low)
    out = retarget.repose(pose[None], retarget.body_of(pose[None], level), target)[0]
    assert abs(out[feet, 1].min()) < 1e-9 * np.ptp(level[:, 1])
    back = retarget.repose(out[None], target, retarget.body_of(pose[None], level))[0]
    np.testing.assert_allclose(back, pose, atol=1e-9 * np.ptp(level[:, 1]))


def test_a_segment_whose_joints_lie_on_one_line_is_named():
    rest = _rest()
    assert retarget.flat_segments(retarget.body_of(rest[None], rest), size=10.0) == []
    rest[RIGHT_HIP] = rest[LEFT_HIP]
    assert retarget.flat_segments(retarget.body_of(rest[None], rest), size=10.0) == [
        "pelvis (Hips, LeftUpLeg, RightUpLeg, Spine)"]
