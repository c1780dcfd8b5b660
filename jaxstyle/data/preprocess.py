"""Preprocessing of motion clips: resampling, canonical placement, windows, standardisation.

Pure NumPy over [frames, joints, 3] world positions of the 21-joint model skeleton (y up). Defaults (SPEC 3.2):
ground at y = 0, first frame's root at the origin facing +z, short clips edge-padded with a mask, per-(joint, axis)
statistics of the training split.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Iterable

import numpy as np

from jaxstyle import skeleton


def resample_positions(frames: int, src_fps: float, dst_fps: float) -> np.ndarray:
    """Where the frames of ``resample`` fall in the source clip: fractional source frame indices [F']."""
    if src_fps <= 0 or dst_fps <= 0:
        raise ValueError(f"frame rates must be positive, got {src_fps} and {dst_fps}")
    ratio = src_fps / dst_fps
    step = round(ratio)
    if step >= 1 and abs(ratio - step) < 1e-3 * step:
        return np.arange(0, frames, step, dtype=np.float64)
    duration = (frames - 1) / src_fps
    times = np.arange(int(np.floor(duration * dst_fps + 1e-9)) + 1) / dst_fps
    return np.minimum(times * src_fps, frames - 1)


def interpolate_frames(values: np.ndarray, positions: np.ndarray) -> np.ndarray:
    """values [F, ...] sampled at fractional frame `positions` [F'] (linear in time, clamped at the ends)."""
    frames = values.shape[0]
    positions = np.clip(np.asarray(positions, np.float64), 0, frames - 1)
    low = np.floor(positions).astype(int)
    high = np.minimum(low + 1, frames - 1)
    w = (positions - low).reshape((-1,) + (1,) * (values.ndim - 1))
    return values[low] * (1 - w) + values[high] * w


def resample(positions: np.ndarray, src_fps: float, dst_fps: float) -> np.ndarray:
    """Positions [F, J, 3] at `src_fps` resampled to `dst_fps`: every n-th frame for a whole ratio
    (120 -> 30, as the peers do), else linear interpolation in time."""
    where = resample_positions(positions.shape[0], src_fps, dst_fps)
    if np.all(where == np.round(where)):
        return positions[where.astype(int)]
    return interpolate_frames(positions, where)


def unresample(values: np.ndarray, positions: np.ndarray, frames: int) -> np.ndarray:
    """The inverse of ``resample``: values [F', ...] known at source frames `positions` back on frames 0..frames-1."""
    positions = np.asarray(positions, np.float64)
    target = np.arange(frames, dtype=np.float64)
    j = np.clip(np.searchsorted(positions, target, side="right") - 1, 0, len(positions) - 1)
    nxt = np.minimum(j + 1, len(positions) - 1)
    span = np.where(nxt > j, positions[nxt] - positions[j], 1.0)
    w = np.clip((target - positions[j]) / span, 0.0, 1.0)
    w = np.where(nxt > j, w, 0.0).reshape((-1,) + (1,) * (values.ndim - 1))
    return values[j] * (1 - w) + values[nxt] * w


def facing_yaw(positions: np.ndarray) -> float:
    """Heading angle (radians about +y) of one pose [J, 3]: 0 when facing +z.

    forward = across x up, with across = (left - right) shoulders + hips.
    """
    across = (positions[skeleton.LEFT_SHOULDER] - positions[skeleton.RIGHT_SHOULDER]
              + positions[skeleton.LEFT_HIP] - positions[skeleton.RIGHT_HIP])
    forward = np.cross(across, np.array([0.0, 1.0, 0.0]))
    if np.hypot(forward[0], forward[2]) < 1e-9:
        return 0.0
    return float(np.arctan2(forward[0], forward[2]))


def rotate_y(positions: np.ndarray, angle: float) -> np.ndarray:
    """Positions [..., 3] turned by `angle` radians about +y (x toward -z for positive angles)."""
    return turn_y(positions, np.cos(angle), np.sin(angle))


def turn_y(positions: np.ndarray, cos, sin) -> np.ndarray:
    """Positions [..., 3] turned about +y by the angle of (cos, sin), scalars or arrays broadcasting over [...]."""
    x, y, z = positions[..., 0], positions[..., 1], positions[..., 2]
    return np.stack([cos * x + sin * z, y, -sin * x + cos * z], axis=-1)


@dataclasses.dataclass(frozen=True)
class Placement:
    """The rigid move that puts a clip in canonical placement: p' = R_y(yaw) (p - offset)."""

    offset: np.ndarray  # [3]
    yaw: float

    def apply(self, positions: np.ndarray) -> np.ndarray:
        return rotate_y(positions - self.offset, self.yaw)

    def undo(self, positions: np.ndarray) -> np.ndarray:
        return rotate_y(positions, -self.yaw) + self.offset


def canonical_placement(positions: np.ndarray, *, floor: bool = True, frame: int = 0) -> Placement:
    """The placement that puts frame `frame`'s root of a clip [F, J, 3] at x = z = 0, its heading (from hips
    and shoulders) along +z, and, with `floor`, the clip's lowest foot-joint height at y = 0."""
    offset = np.zeros(3)
    if floor:
        offset[1] = positions[:, list(skeleton.FOOT_JOINTS), 1].min()
    offset[[0, 2]] = positions[frame, skeleton.ROOT, [0, 2]]
    return Placement(offset, -facing_yaw(positions[frame]))


def window_starts(length: int, window: int, stride: int) -> list[int]:
    """Start frames of the windows of a clip: every `stride` frames, plus one flush with the end."""
    if length <= window:
        return [0]
    starts = list(range(0, length - window + 1, stride))
    if starts[-1] != length - window:
        starts.append(length - window)
    return starts


def cut_window(positions: np.ndarray, start: int, window: int) -> tuple[np.ndarray, int]:
    """A [window, J, 3] slice from `start`, padded by repeating the last frame; and its valid length."""
    piece = positions[start:start + window]
    length = piece.shape[0]
    if length < window:
        pad = np.repeat(piece[-1:], window - length, axis=0)
        piece = np.concatenate([piece, pad], axis=0)
    return piece, length


def window_table(clip_lengths: np.ndarray, window: int, stride: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Every window of clips of the given frame counts: clip index [N], start frame [N], valid length [N]."""
    clips, starts, lengths = [], [], []
    for c, length in enumerate(np.asarray(clip_lengths).tolist()):
        s = np.asarray(window_starts(length, window, stride), np.int32)
        clips.append(np.full(len(s), c, np.int32))
        starts.append(s)
        lengths.append(np.minimum(window, length - s).astype(np.int32))
    return np.concatenate(clips), np.concatenate(starts), np.concatenate(lengths)


def window_placements(first_frames: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shifts [N, 3] and turns (cos, sin) [N, 2] for ``place_windows`` that put each window's first root at
    the origin facing +z (heights kept), from first_frames [N, J, 3]; as ``canonical_placement(window,
    floor=False)`` one window at a time."""
    shift = np.zeros((len(first_frames), 3))
    turn = np.zeros((len(first_frames), 2))
    for k, pose in enumerate(first_frames):
        placement = canonical_placement(pose[None], floor=False)
        shift[k] = placement.offset
        turn[k] = np.cos(placement.yaw), np.sin(placement.yaw)
    return shift, turn


def place_windows(pieces: np.ndarray, shift: np.ndarray, turn: np.ndarray) -> np.ndarray:
    """Windows [N, T, J, 3] moved by ``window_placements``' shifts [N, 3] and turns [N, 2]."""
    expand = (slice(None),) + (None,) * (pieces.ndim - 2)
    return turn_y(pieces - shift[expand], turn[:, 0][expand], turn[:, 1][expand])


def cut_windows(frames: np.ndarray, first_rows: np.ndarray, lengths: np.ndarray, window: int) -> np.ndarray:
    """Windows [N, window, J, 3] of concatenated clip frames: `window` rows from each first row, the
    rows past a window's valid length repeating its last valid frame (as ``cut_window`` pads)."""
    t = np.minimum(np.arange(window)[None, :], np.asarray(lengths)[:, None] - 1)
    return frames[np.asarray(first_rows)[:, None] + t]


def length_mask(lengths: np.ndarray, window: int) -> np.ndarray:
    """[N, window] booleans: True on the valid frames of each window."""
    return np.arange(window)[None, :] < np.asarray(lengths)[:, None]


def to_representation(positions):
    """Positions [..., T, J, 3] as the model sees them: every joint but the root relative to the root, the
    root where it is (its trajectory in the window's canonical frame). Works on NumPy and JAX arrays."""
    xp = np if isinstance(positions, np.ndarray) else _jnp()
    return xp.concatenate([positions[..., :1, :], positions[..., 1:, :] - positions[..., :1, :]], axis=-2)


def from_representation(values):
    """The inverse of ``to_representation``: world positions [..., T, J, 3]."""
    xp = np if isinstance(values, np.ndarray) else _jnp()
    return xp.concatenate([values[..., :1, :], values[..., 1:, :] + values[..., :1, :]], axis=-2)


def _jnp():
    import jax.numpy as jnp
    return jnp


def streamed_standardization(valid_frames: Callable[[], Iterable[np.ndarray]],
                             min_std: float = 1e-3) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std [J, 3] of frames that come in chunks [n_k, J, 3], one chunk in memory at a time.

    ``valid_frames()`` is called twice (mean, then spread). The sums run frame by frame, as NumPy's mean/std(axis=0)
    of the concatenation do, so the result is bit-identical however it is chunked.
    """
    total, count = None, 0
    for chunk in valid_frames():
        total = _running_sum(total, chunk)
        count += len(chunk)
    if count == 0:
        raise ValueError("no valid frames to standardise")
    mean = np.true_divide(total, count, out=total, casting="unsafe")
    spread = None
    for chunk in valid_frames():
        d = chunk - mean
        spread = _running_sum(spread, d * d)
    std = np.sqrt(np.true_divide(spread, count))
    return mean.astype(np.float32), np.maximum(std, min_std).astype(np.float32)


def _running_sum(carry: np.ndarray | None, chunk: np.ndarray) -> np.ndarray:
    """carry + chunk[0] + chunk[1] + ..., added in that order."""
    if len(chunk) == 0:
        return carry
    return np.add.reduce(chunk if carry is None else np.concatenate([carry[None], chunk]), axis=0)
