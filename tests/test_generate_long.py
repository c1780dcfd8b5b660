"""Motions longer than one model window: chained from overlapping generator windows."""

import numpy as np
import pytest

from jaxstyle import retarget, skeleton, transfer
from jaxstyle.data import preprocess, synthetic

SECONDS = 10.0


def _speed(motion: np.ndarray) -> np.ndarray:
    return np.linalg.norm(np.diff(motion, axis=1), axis=-1)  # [n, frames - 1, J]


def test_chaining_windows_of_one_motion_gives_that_motion_back():
    """Windows cut from one long walk, each moved to the origin and turned, chain back into the walk."""
    positions = retarget.model_positions(synthetic.render(synthetic.sample_content("walk", 0), "old", fps=30.0))
    window, frames = 32, positions.shape[0]
    hop = window - transfer.seam_overlap(window)
    starts = np.arange(0, frames - window + hop, hop)  # the last piece reaches the end
    assert len(starts) >= 3 and starts[-1] + window >= frames
    rng = np.random.default_rng(0)
    pieces = []
    for start in starts:
        piece, _ = preprocess.cut_window(positions, int(start), window)
        pieces.append(preprocess.rotate_y(preprocess.canonical_placement(piece, floor=False).apply(piece),
                                          rng.uniform(-np.pi, np.pi)))
    decoy = pieces[1][::-1]  # a candidate that does not go on from the motion: never chosen
    candidates = np.stack([np.stack([decoy, p]) for p in pieces[1:]])
    chained, seams = transfer.chain_windows(pieces[0], candidates, frames)
    assert chained.shape == positions.shape
    # each piece was joined at its first frame, none entered later: a seam every hop
    assert seams == [int(s) for s in starts[1:]]
    cos, sin, shift = transfer.ground_fit(chained, positions)
    placed = preprocess.turn_y(chained, cos, sin) + shift
    np.testing.assert_allclose(placed, positions, atol=1e-6 * retarget.skeleton_height(positions))


def test_a_long_walk_has_the_asked_length_and_no_faster_seams(pretrained):
    frames = int(round(SECONDS * pretrained.fps))
    motion = transfer.generate(pretrained, "walk", None, 2, 0, frames=frames)
    assert motion.shape == (2, frames, skeleton.NUM_JOINTS, 3) and np.isfinite(motion).all()
    again, seams = transfer.long_motions(pretrained, "walk", 2, 0, frames)
    np.testing.assert_allclose(again, motion, rtol=1e-6)
    near = transfer.near_seams(seams, frames, pretrained.window)
    assert near.sum() >= 10 * 9 and (~near).sum() >= 10 * 9
    seam, rest = np.percentile(_speed(motion)[near], 99), np.percentile(_speed(motion)[~near], 99)
    assert seam <= rest, f"99th percentile of the joint speed: {seam:.3f} near seams, {rest:.3f} elsewhere"
    # The root path goes on across the seams: it ends far from where it started, as far as a walk of
    # ten seconds goes without turning back (one window alone covers about a tenth of it).
    root = motion[:, :, skeleton.ROOT][..., [0, 2]]
    travelled = np.linalg.norm(np.diff(root, axis=1), axis=-1).sum(axis=1)
    net = np.linalg.norm(root[:, -1] - root[:, 0], axis=-1)
    one_window = np.linalg.norm(root[:, pretrained.window - 1] - root[:, 0], axis=-1)
    assert (net > 0.7 * travelled).all() and (net > 5 * one_window).all(), (net, travelled, one_window)


def test_a_punch_uses_only_the_frames_its_training_windows_had_and_chains_without_faster_seams(pretrained):
    """Xia's punch clips are shorter than a window (their training windows hold 20-25 of 32 frames):
    the generator never fitted the frames past them, so a punch is one window of those frames and a
    long punch is chained from them (with the whole window, the seams came out 3x faster).
    Seams lie every 10-14 frames there, so they are held against single punch windows (no seam)."""
    frames = pretrained.action_frames("punch")
    assert frames < pretrained.window and pretrained.action_frames("walk") == pretrained.window
    one = transfer.generate(pretrained, "punch", None, 16, 1)
    assert one.shape == (16, frames, skeleton.NUM_JOINTS, 3) and np.isfinite(one).all()
    motion, seams = transfer.long_motions(pretrained, "punch", 2, 0, int(round(SECONDS * pretrained.fps)))
    seam = np.percentile(_speed(motion)[transfer.near_seams(seams, motion.shape[1], frames)], 99)
    alone = np.percentile(_speed(one), 99)
    assert seam <= alone, f"99th percentile of the joint speed: {seam:.3f} near seams, {alone:.3f} in single windows"


def test_a_draw_may_be_entered_past_its_first_frame():
    """A continuation that matches the motion only from its 5th frame on is entered there."""
    positions = retarget.model_positions(synthetic.render(synthetic.sample_content("walk", 0), "old", fps=30.0))
    window = 32
    overlap = transfer.seam_overlap(window)
    first = positions[:window]
    late = positions[window - overlap - 5:2 * window - overlap - 5]  # its frame 5 goes on from `first`
    decoy = positions[window + 10:2 * window + 10]
    out = transfer.continue_motion(first, np.stack([decoy, late]), overlap, transfer.max_entry(window))
    np.testing.assert_allclose(out, positions[:out.shape[0]], atol=1e-9)
    assert out.shape[0] == 2 * window - overlap - 5


def test_too_few_windows_for_the_length_asked_is_an_error():
    first = np.zeros((32, skeleton.NUM_JOINTS, 3))
    with pytest.raises(ValueError, match="1 further windows make 56 of the 200 frames asked for"):
        transfer.chain_windows(first, np.zeros((1, 2, 32, skeleton.NUM_JOINTS, 3)), 200)


def test_an_action_without_training_windows_is_refused(pretrained):
    # the Xia label set names "trans" (transitions), but none of the 48 clips in ../shared/data is one
    assert "trans" in pretrained.actions and "trans" not in pretrained.trained_actions
    with pytest.raises(transfer.TransferError, match="action 'trans' had no training windows in this run's split"):
        transfer.generate(pretrained, "trans", None, 1, 0)


def test_a_motion_too_short_is_refused(pretrained):
    with pytest.raises(transfer.TransferError, match=r"4 frames \(0.13 s\) asked for; at least 8"):
        transfer.generate(pretrained, "walk", None, 1, 0, frames=4)
