"""Foot contacts on real captures, planting, the closed-form IK warm start and the IK's frame buckets."""

import numpy as np
import pytest

from conftest import data_dir
from jaxstyle import bvh, contacts, kinematics, retarget


def _real(name: str):
    motion = bvh.read(data_dir("xia") / f"{name}.bvh")
    positions = retarget.model_positions(motion)
    return motion, positions, retarget.skeleton_height(positions)


def test_contacts_of_a_real_walk_alternate_and_cover_every_frame():
    motion, positions, height = _real("neutral_01_000")
    contact = contacts.detect(positions, motion.fps, height)
    assert contact.shape == (motion.num_frames, 4)
    share = contact.mean(axis=0)
    assert ((share > 0.25) & (share < 0.75)).all(), share  # each foot joint is down part of the time
    left, right = contact[:, :2].any(axis=1), contact[:, 2:].any(axis=1)
    assert (left | right).mean() > 0.95  # a walk has no flight phase
    assert (left & ~right).mean() > 0.1 and (right & ~left).mean() > 0.1  # single support on each side
    # the planted joints hardly move: the content's own skate is a small fraction of its swing speed
    speed = np.linalg.norm(np.diff(positions[:, contacts.FOOT][..., [0, 2]], axis=0), axis=-1) * motion.fps
    assert contacts.skate(positions, contact, motion.fps) < 0.1 * speed.mean()


def test_contacts_of_a_jump_leave_the_flight_out_and_a_punch_stays_planted():
    motion, positions, height = _real("neutral_16_000")
    airborne = ~contacts.detect(positions, motion.fps, height).any(axis=1)
    feet = positions[:, contacts.FOOT, 1].min(axis=1)
    assert airborne.any()
    assert feet[airborne].min() > feet[~airborne].max() - 0.02 * height  # flight frames are the high ones
    motion, positions, height = _real("neutral_18_000")
    assert contacts.detect(positions, motion.fps, height).mean() > 0.9


def test_plant_holds_a_sliding_foot_still_and_eases_out():
    frames, fps = 60, 30.0
    positions = np.zeros((frames, 21, 3))
    positions[:, :, 0] = np.linspace(0.0, 3.0, frames)[:, None]  # everything slides along x
    contact = np.zeros((frames, 4), bool)
    contact[20:40, 0] = True  # the left ankle is planted on frames 20-39
    targets, weights = contacts.plant(positions, contact, fps)
    ankle = contacts.FOOT[0]
    np.testing.assert_allclose(targets[20:40, ankle] - targets[20, ankle], 0.0, atol=1e-12)  # held still
    assert contacts.skate(targets, contact, fps) == pytest.approx(0.0, abs=1e-12)
    assert contacts.skate(positions, contact, fps) == pytest.approx(3.0 / (frames - 1) * fps)
    ramp = int(round(contacts.RAMP_SECONDS * fps))
    np.testing.assert_allclose(targets[:20 - ramp], positions[:20 - ramp])  # untouched away from the contact
    step = 3.0 / (frames - 1)
    edge_shift = 9.5 * step  # from the first (or last) contact frame to the contact's mean
    # no jump at the edges: the shift is spread evenly over the ramp
    assert np.abs(np.diff(targets[:, ankle, 0])).max() == pytest.approx(step + edge_shift / (ramp + 1))
    others = [j for j in range(21) if j != ankle]
    np.testing.assert_array_equal(targets[:, others], positions[:, others])
    assert (weights[20:40, ankle] == contacts.WEIGHT).all() and weights.sum() == 21 * frames + 20 * (
        contacts.WEIGHT - 1)


def test_fit_rotations_puts_another_clip_on_the_skeleton_in_closed_form():
    content, _, _ = _real("neutral_01_000")
    other, targets, height = _real("old_01_000")
    n = min(content.num_frames, other.num_frames)
    targets = targets[:n]
    joints, points = retarget.model_points(content)
    local = np.repeat(content.local_positions[:1], n, axis=0)
    local[:, 0] = targets[:, 0]  # root on its target, as transfer.to_bvh does

    def error(rotations):
        reached = retarget.place_points(*kinematics.fk(rotations, local, content.parents_tuple), joints, points)
        return np.linalg.norm(reached - targets, axis=-1) / height

    start = content.rotations[:n]
    fitted = kinematics.fit_rotations(targets, start, local, content.parents_tuple, joints, points)
    np.testing.assert_allclose(np.linalg.norm(fitted, axis=-1), 1.0, atol=1e-9)
    assert error(start).mean() > 0.05
    assert error(fitted).mean() < 0.005 and error(fitted).max() < 0.03  # the two skeletons differ a little


def test_ik_frame_buckets_share_one_compile():
    sizes = [kinematics.bucket_frames(n) for n in range(1, 3000)]
    assert all(b >= n for n, b in zip(range(1, 3000), sizes))
    assert all(b <= max(32, 1.25 * n) for n, b in zip(range(1, 3000), sizes))
    assert len(set(sizes)) < 40
    motion = bvh.read(data_dir("xia") / "neutral_01_000.bvh")  # 327 frames
    joints, points = retarget.model_points(motion)
    compiled = []
    for n, steps in ((321, 3), (327, 5)):  # both pad to 384 frames, as test_transfer's real clips do
        targets = retarget.model_positions(bvh.select_frames(motion, slice(0, n)))
        height = retarget.skeleton_height(targets)
        result = kinematics.inverse_kinematics(targets, motion.rotations[:n], motion.local_positions[:n],
                                               motion.parents_tuple, joints, points, scale=height, steps=steps)
        assert result.rotations.shape == (n, motion.num_joints, 4) and result.errors.shape == (n, 21)
        assert result.errors.max() / height < 2e-3  # warm-started at the answer, it stays: padding pulls nothing
        compiled.append(kinematics._solve_ik._cache_size())
    assert compiled[1] == compiled[0]  # another length and step count, no new compile


# -- the foot-skate ratio of the GMD evaluation code ----------------------------------------------


def _sliding_toe(frames, fps, height, lift, speed, moving, toe=0):
    """[frames, 21, 3]: every joint still at 10 body heights except one toe at `lift` above the floor, which
    slides along x at `speed` (body heights per second) over the steps `moving` and stands still otherwise."""
    positions = np.zeros((frames, 21, 3))
    positions[:, :, 1] = 10.0 * height
    joint = contacts.TOE_JOINTS[toe]
    steps = np.zeros(frames - 1)
    steps[list(moving)] = speed * height / fps
    positions[:, joint, 0] = np.concatenate([[0.0], np.cumsum(steps)])
    positions[:, joint, 1] = lift * height
    return positions


def test_skating_ratio_in_gmd_units_counts_the_steps_whose_window_is_fast():
    # GMD's own units: metres at 20 fps, a body 1.5 m high. The toe slides at 0.6 m/s, 0.04 m above the floor,
    # over steps 10-19 of 39. A step skates where its own speed (0.6) and the mean over the 5 steps around it
    # exceed 0.5 m/s: 5 moving steps in the window (0.6) do, 4 (0.48) do not, so steps 12-17 skate: 6 of 39.
    assert contacts.ratio_window(20.0) == 5
    h = contacts.RATIO_BODY_HEIGHT
    positions = _sliding_toe(40, 20.0, h, 0.04 / h, 0.6 / h, range(10, 20))
    assert contacts.skating_ratio(positions, 20.0, h) == pytest.approx(6 / 39)
    # at 0.06 m the foot is off the floor, at 0.45 m/s it is slow enough: no skate
    assert contacts.skating_ratio(_sliding_toe(40, 20.0, h, 0.06 / h, 0.6 / h, range(10, 20)), 20.0, h) == 0.0
    assert contacts.skating_ratio(_sliding_toe(40, 20.0, h, 0.04 / h, 0.45 / h, range(10, 20)), 20.0, h) == 0.0


def test_skating_ratio_in_body_heights_at_another_frame_rate_and_scale():
    # 30 fps, a body 2 units high: the window is 7 steps (0.233 s), the thresholds 0.0333 heights and 0.333
    # heights per second. At 0.5 heights/s over steps 10-19, a step skates with 5 or more moving steps of its 7
    # (5/7 * 0.5 = 0.357 > 0.333; 4/7 * 0.5 = 0.286 is not): steps 11-18, 8 of 39.
    assert contacts.ratio_window(30.0) == 7 and contacts.ratio_window(60.0) == 15
    positions = _sliding_toe(40, 30.0, 2.0, 0.02, 0.5, range(10, 20))
    assert contacts.skating_ratio(positions, 30.0, 2.0) == pytest.approx(8 / 39)
    # the same motion in other units (x 50) and above another floor gives the same ratio
    lifted = positions * 50.0
    lifted[..., 1] += 7.0
    assert contacts.skating_ratio(lifted, 30.0, 100.0, floor=7.0) == pytest.approx(8 / 39)
    # the other toe sliding at the same time counts once; on other steps, it adds its own
    both = positions.copy()
    right = _sliding_toe(40, 30.0, 2.0, 0.02, 0.5, range(10, 20), toe=1)
    both[:, contacts.TOE_JOINTS[1]] = right[:, contacts.TOE_JOINTS[1]]
    assert contacts.skating_ratio(both, 30.0, 2.0) == pytest.approx(8 / 39)
    later = _sliding_toe(40, 30.0, 2.0, 0.02, 0.5, range(25, 35), toe=1)
    both[:, contacts.TOE_JOINTS[1]] = later[:, contacts.TOE_JOINTS[1]]
    assert contacts.skating_ratio(both, 30.0, 2.0) == pytest.approx(16 / 39)
    # a batch with lengths: only a motion's own steps count (the first 20 frames hold steps 10-18)
    batch = contacts.skating_ratio(np.stack([positions, positions]), 30.0, 2.0, lengths=[40, 20])
    # steps 10-18 of 19: 5+ moving steps in the window for 11-17 (step 18's window 15-21 holds 15-18: 4)
    np.testing.assert_allclose(batch, [8 / 39, 7 / 19])
    assert np.isnan(contacts.skating_ratio(positions[:1], 30.0, 2.0))


def test_skating_ratio_window_mean_is_scipys_uniform_filter_with_zeros_beyond_the_ends():
    from scipy.ndimage import uniform_filter1d
    values = np.random.default_rng(0).uniform(0, 2, (3, 17))
    for size in (1, 5, 7, 15):
        np.testing.assert_allclose(contacts.centred_mean(values, size),
                                   uniform_filter1d(values, size=size, axis=-1, mode="constant"), atol=1e-12)
