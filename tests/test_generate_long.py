"""Motions longer than one model window: chained from overlapping generator windows."""

import numpy as np
import pytest

from jaxstyle import inference, retarget, skeleton, transfer
from jaxstyle.data import preprocess, synthetic

SECONDS = 10.0


@pytest.fixture(scope="module")
def pretrained():
    return inference.load_pretrained()


def _near_seams(frames: int, window: int) -> np.ndarray:
    """[frames - 1] whether the step from frame i to i + 1 lies within 2 frames of a cross-fade."""
    starts, overlap = transfer.continuation_starts(frames, window)
    near = np.zeros(frames - 1, bool)
    for start in starts[1:]:
        near[max(0, start - 2):start + overlap + 2] = True
    return near


def test_chaining_windows_of_one_motion_gives_that_motion_back():
    """Windows cut from one long walk, each moved to the origin and turned, chain back into the walk."""
    positions = retarget.model_positions(synthetic.render(synthetic.sample_content("walk", 0), "old", fps=30.0))
    window, frames = 32, positions.shape[0]
    starts, _ = transfer.continuation_starts(frames, window)
    assert len(starts) >= 3 and starts[-1] + window >= frames
    rng = np.random.default_rng(0)
    pieces = []
    for start in starts:
        piece, _ = preprocess.cut_window(positions, int(start), window)
        pieces.append(preprocess.rotate_y(preprocess.canonical_placement(piece, floor=False).apply(piece),
                                          rng.uniform(-np.pi, np.pi)))
    decoy = pieces[1][::-1]  # a candidate that does not go on from the motion: never chosen
    candidates = np.stack([np.stack([decoy, p]) for p in pieces[1:]])
    chained = transfer.chain_windows(pieces[0], candidates, frames)
    assert chained.shape == positions.shape
    cos, sin, shift = transfer.ground_fit(chained, positions)
    placed = preprocess.turn_y(chained, cos, sin) + shift
    np.testing.assert_allclose(placed, positions, atol=1e-6 * retarget.skeleton_height(positions))


def test_a_long_walk_has_the_asked_length_and_no_faster_seams(pretrained):
    frames = int(round(SECONDS * pretrained.fps))
    motion = transfer.generate(pretrained, "walk", None, 2, 0, frames=frames)
    assert motion.shape == (2, frames, skeleton.NUM_JOINTS, 3) and np.isfinite(motion).all()
    speed = np.linalg.norm(np.diff(motion, axis=1), axis=-1)  # [n, frames - 1, J]
    near = _near_seams(frames, pretrained.window)
    assert near.sum() >= 10 * 9 and (~near).sum() >= 10 * 9
    seam, rest = np.percentile(speed[:, near], 99), np.percentile(speed[:, ~near], 99)
    assert seam <= rest, f"99th percentile of the joint speed: {seam:.3f} near seams, {rest:.3f} elsewhere"
    # The root path goes on across the seams: it ends far from where it started, as far as a walk of
    # ten seconds goes without turning back (one window alone covers about a tenth of it).
    root = motion[:, :, skeleton.ROOT][..., [0, 2]]
    travelled = np.linalg.norm(np.diff(root, axis=1), axis=-1).sum(axis=1)
    net = np.linalg.norm(root[:, -1] - root[:, 0], axis=-1)
    one_window = np.linalg.norm(root[:, pretrained.window - 1] - root[:, 0], axis=-1)
    assert (net > 0.7 * travelled).all() and (net > 5 * one_window).all(), (net, travelled, one_window)


def test_a_motion_too_short_is_refused(pretrained):
    with pytest.raises(transfer.TransferError, match=r"4 frames \(0.13 s\) asked for; at least 8"):
        transfer.generate(pretrained, "walk", None, 1, 0, frames=4)
