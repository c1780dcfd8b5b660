"""Paired windows: the same content performed in another style, aligned in time.

A pair target makes style transfer supervised: content k in style s, restyled to s', should look like content k
performed in s', frame for frame. The synthetic set renders every content in all eight styles with one timing, so
the window of the same content, style s' and start frame is the exact answer. Xia records each content index and
take in all eight styles (``neutral_18_000.bvh``, ``old_18_000.bvh``, ...): different performances, aligned by
dynamic time warping on per-clip standardised signals that carry the phase of the motion but not its style's
amplitudes (``phase_signals``), the counterpart resampled along the warp to the content window's timing. These are
weak pairs: two performances differ in more than style and tempo. Pairs are drawn only between training clips, so
validation files never serve as targets.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from jaxstyle import skeleton
from jaxstyle.data import preprocess
from jaxstyle.data.xia import DataError

PAIRED_DATASETS = ("synthetic", "xia")


@dataclasses.dataclass(frozen=True)
class PairTable:
    """targets [N, S, T, J, 3] canonical positions; valid [N, S]: whether window n has a style-s target."""

    targets: np.ndarray
    valid: np.ndarray


def content_key(clip_name: str) -> str:
    """What a clip shares with its counterparts in the other styles: the name after the style.

    ``old_18_000.bvh`` -> ``18_000.bvh``; ``synthetic_old_walk_003.bvh`` -> ``walk_003.bvh``.
    """
    name = clip_name[len("synthetic_"):] if clip_name.startswith("synthetic_") else clip_name
    style, sep, rest = name.partition("_")
    if not sep or not rest:
        raise DataError(f"{clip_name}: cannot tell the style from the content in this name")
    return rest


def phase_signals(clip: np.ndarray) -> np.ndarray:
    """Per-frame signals [F, K] of a canonically placed clip [F, J, 3], each standardised over the clip.

    Root speed and height, each foot's height and fore-aft offset from the root, each hand's offset from the
    root: they follow the motion's phase (steps, punches, kicks), and standardising each over its clip removes
    the amplitudes that a style changes (a stooped old walk, a high strutting step).
    """
    root = clip[:, skeleton.ROOT]
    speed = np.linalg.norm(np.diff(root[:, [0, 2]], axis=0, prepend=root[:1, [0, 2]]), axis=-1)
    speed[0] = speed[1] if len(speed) > 1 else 0.0
    signals = [speed[:, None], root[:, 1:2]]
    for joint in skeleton.FOOT_JOINTS + skeleton.HAND_JOINTS:
        rel = clip[:, joint] - root
        signals.append(rel if joint in skeleton.HAND_JOINTS else rel[:, 1:])
    x = np.concatenate(signals, axis=-1)
    return (x - x.mean(0)) / np.maximum(x.std(0), 1e-6)


def dtw_path(a: np.ndarray, b: np.ndarray) -> list[tuple[int, int]]:
    """The monotone path [(i, j), ...] from (0, 0) to (Fa - 1, Fb - 1) of least total distance."""
    cost = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(-1))
    n, m = cost.shape
    acc = np.full((n + 1, m + 1), np.inf)
    acc[0, 0] = 0.0
    for i in range(1, n + 1):
        row, prev = acc[i], acc[i - 1]
        for j in range(1, m + 1):
            row[j] = cost[i - 1, j - 1] + min(prev[j - 1], prev[j], row[j - 1])
    path, i, j = [], n, m
    while i > 0 and j > 0:
        path.append((i - 1, j - 1))
        step = int(np.argmin((acc[i - 1, j - 1], acc[i - 1, j], acc[i, j - 1])))
        i, j = (i - 1, j - 1) if step == 0 else (i - 1, j) if step == 1 else (i, j - 1)
    return path[::-1]


def time_map(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """For each frame of clip a [Fa, J, 3]: the (fractional, non-decreasing) frame of clip b it matches."""
    path = dtw_path(phase_signals(a), phase_signals(b))
    matched = np.zeros(a.shape[0])
    counts = np.zeros(a.shape[0])
    for i, j in path:
        matched[i] += j
        counts[i] += 1
    matched /= counts
    return np.maximum.accumulate(matched)


def _aligned_window(clip: np.ndarray, frames: np.ndarray, window: int, length: int) -> np.ndarray:
    """The counterpart clip sampled at `frames` (the content window's valid frames), padded and placed."""
    piece = preprocess.interpolate_frames(clip, frames).astype(np.float32)
    piece, _ = preprocess.cut_window(piece, 0, window)
    piece = preprocess.canonical_placement(piece[:length], floor=False).apply(piece)
    return piece.astype(np.float32)


def pair_table(ds) -> PairTable:
    """The pair targets of every training window of a synthetic or Xia ``MotionDataset``, per style: the
    target window (canonical positions on the window's own frames and mask) and whether it exists."""
    if ds.spec.dataset not in PAIRED_DATASETS:
        raise DataError(f"dataset {ds.spec.dataset!r} has no paired clips (pairs exist for "
                        f"{', '.join(PAIRED_DATASETS)}); set loss.pair=0")
    n, t, j, _ = ds.windows.shape
    num_styles = len(ds.styles)
    targets = np.zeros((n, num_styles, t, j, 3), np.float32)
    valid = np.zeros((n, num_styles), bool)
    train_clips = np.flatnonzero(~ds.clip_is_val)
    by_key: dict[str, dict[int, int]] = {}
    for c in train_clips:
        by_key.setdefault(content_key(ds.clip_names[c]), {})[int(ds.clip_style[c])] = int(c)
    windows_of = {int(c): np.flatnonzero(ds.window_clip == c) for c in train_clips}
    for c in train_clips:
        for style, other in by_key[content_key(ds.clip_names[c])].items():
            idx = windows_of[int(c)]
            if other == c:
                targets[idx, style], valid[idx, style] = ds.windows[idx], True
                continue
            if ds.spec.dataset == "synthetic":
                _fill_synthetic(ds, idx, windows_of[other], style, targets, valid)
            else:
                warp = time_map(ds.clip(int(c)), ds.clip(other))
                for w in idx:
                    start, length = int(ds.window_start[w]), int(ds.lengths[w])
                    targets[w, style] = _aligned_window(ds.clip(other), warp[start:start + length], t,
                                                        length)
                    valid[w, style] = True
    return PairTable(targets, valid)


def _fill_synthetic(ds, idx: np.ndarray, other_idx: np.ndarray, style: int, targets: np.ndarray,
                    valid: np.ndarray) -> None:
    """Synthetic styles share a content's timing: the target is the other clip's window at the same start."""
    by_start = {int(ds.window_start[w]): int(w) for w in other_idx}
    for w in idx:
        match = by_start.get(int(ds.window_start[w]))
        if match is not None and ds.lengths[match] == ds.lengths[w]:
            targets[w, style], valid[w, style] = ds.windows[match], True


def batch_targets(table: PairTable, ds, idx: np.ndarray, reference_idx: np.ndarray) -> dict[str, np.ndarray]:
    """Model-space targets [B, T, J, 3] and validity [B] of windows `idx` restyled like `reference_idx`.

    The target of window idx[i] is its content performed in the style of window reference_idx[i].
    """
    styles = ds.style[reference_idx]
    target = table.targets[idx, styles]
    return {"target": ds.normalize(target), "target_valid": table.valid[idx, styles]}
