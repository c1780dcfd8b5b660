"""Foot contacts of a motion, the foot skate of a motion during them, IK targets that plant the feet, and the
foot-skate ratio of the GMD evaluation code.

Positions are [F, 21, 3] model joints, y up. A foot joint (``skeleton.FOOT_JOINTS``) is in contact where it is both
low (within ``HEIGHT`` of its lowest 5 % of frames) and slow (under ``SPEED``), in skeleton heights.

The foot-skate ratio (``skating_ratio``) is the figure SMooDi (ECCV 2024) and StyleMotif (ICCV 2025) report. It is
``calculate_skating_ratio`` of the evaluation code of GMD (Karunratanakul et al. 2023,
``data_loaders/humanml/utils/metrics.py``; SMooDi's ``mld/models/metrics/tm2t.py`` holds the same function). There
it reads HumanML3D joint positions: metres, y up, the floor at y = 0 (HumanML3D puts the lowest joint of a clip
there), 20 frames per second, and the two SMPL foot joints 10 and 11 (the toe bases). A step from frame t to t + 1
of one foot skates where

- the foot is below 0.05 m in both frames,
- its horizontal (x, z) speed over the step, |p[t + 1] - p[t]| * 20, is above 0.5 m/s, and
- so is the mean of that speed over the 5 steps centred on it (scipy's ``uniform_filter1d``, ``mode="constant"``:
  steps beyond the sequence count as zero);

a sequence's ratio is the share of its steps on which either foot skates.

Here the same test runs in body heights (``height``, ``retarget.skeleton_height``: the head joint over the lowest
foot joint) at the motion's own frame rate, on our toe joints (``TOE_JOINTS``, the counterparts of SMPL's 10 and
11). The metre figures become body heights through ``RATIO_BODY_HEIGHT``, the SMPL body's head joint over its toe
joints in the rest pose (about 0.353 - (-1.144) = 1.50 m for the neutral shape; HumanML3D's skeleton is one
subject's SMPL joints, so this is a close estimate, not that skeleton's own figure): 0.05 m is
``RATIO_HEIGHT`` = 0.0333 body heights, 0.5 m/s is ``RATIO_SPEED`` = 0.333 body heights per second, and the 5
steps at 20 fps are ``RATIO_SECONDS`` = 0.25 s, the odd number of steps nearest to it at the motion's rate
(``ratio_window``: 5 at 20 fps, 7 at 30, 15 at 60).
"""

from __future__ import annotations

import numpy as np

from jaxstyle import skeleton

HEIGHT = 0.04         # of the skeleton height, above the joint's own low level
SPEED = 0.2           # skeleton heights per second
MIN_SECONDS = 0.05    # shorter contacts are dropped
RAMP_SECONDS = 0.1    # a planted foot eases back to the prediction over this long
WEIGHT = 10.0         # IK weight of a planted foot target (other targets weigh 1)

FOOT = np.asarray(skeleton.FOOT_JOINTS)

# The foot-skate ratio of the GMD evaluation code (module docstring), its metre figures in body heights.
RATIO_BODY_HEIGHT = 1.50          # metres: the SMPL body's head joint over its toe joints at rest
RATIO_HEIGHT = 0.05 / RATIO_BODY_HEIGHT   # body heights above the floor (GMD: 0.05 m)
RATIO_SPEED = 0.5 / RATIO_BODY_HEIGHT     # body heights per second (GMD: 0.5 m/s)
RATIO_SECONDS = 5 / 20.0          # the speed's averaging window (GMD: 5 steps at 20 fps)
TOE_JOINTS = np.asarray([skeleton.model_index("LeftToeBase"), skeleton.model_index("RightToeBase")])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, stop) of the runs of True in a [F] boolean array."""
    edges = np.diff(np.concatenate([[0], mask.astype(np.int8), [0]]))
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def detect(positions: np.ndarray, fps: float, height: float) -> np.ndarray:
    """Contact flags [F, 4] of the foot joints (ankle and toe, left then right) of positions [F, 21, 3]."""
    feet = np.asarray(positions, np.float64)[:, FOOT]
    if feet.shape[0] < 2:
        return np.zeros(feet.shape[:2], bool)
    speed = np.linalg.norm(np.gradient(feet, axis=0), axis=-1) * fps / height
    lift = (feet[..., 1] - np.percentile(feet[..., 1], 5, axis=0)) / height
    contact = (lift < HEIGHT) & (speed < SPEED)
    shortest = max(1, int(round(MIN_SECONDS * fps)))
    for k in range(contact.shape[1]):
        for start, stop in _runs(contact[:, k]):
            if stop - start < shortest:
                contact[start:stop, k] = False
    return contact


def skate(positions: np.ndarray, contact: np.ndarray, fps: float) -> float:
    """Mean horizontal speed [units/s] of a foot joint between consecutive frames both in contact (else NaN)."""
    feet = np.asarray(positions, np.float64)[:, FOOT][..., [0, 2]]
    steps = np.linalg.norm(np.diff(feet, axis=0), axis=-1) * fps
    both = contact[1:] & contact[:-1]
    return float(steps[both].mean()) if both.any() else float("nan")


def plant(positions: np.ndarray, contact: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """IK targets that keep the feet still during contacts, and their weights [F, 21].

    A contact holds the joint at its mean predicted position over the contact; the correction fades out linearly
    over ``RAMP_SECONDS`` around it. Planted targets weigh ``WEIGHT``, the rest 1.
    """
    positions = np.asarray(positions, np.float64)
    frames = positions.shape[0]
    ramp = max(1, int(round(RAMP_SECONDS * fps)))
    targets = positions.copy()
    weights = np.ones(positions.shape[:2])
    for k, joint in enumerate(FOOT):
        total, weight = np.zeros((frames, 3)), np.zeros(frames)
        held = np.zeros((frames, 3))
        for start, stop in _runs(contact[:, k]):
            shift = positions[start:stop, joint].mean(axis=0) - positions[start:stop, joint]
            held[start:stop] = shift
            for edge, outward, value in ((start, -1, shift[0]), (stop - 1, 1, shift[-1])):
                for d in range(1, ramp + 1):
                    if 0 <= edge + outward * d < frames:
                        total[edge + outward * d] += (1.0 - d / (ramp + 1)) * value
                        weight[edge + outward * d] += 1.0 - d / (ramp + 1)
        on = contact[:, k]
        correction = np.where(on[:, None], held, total / np.maximum(weight, 1.0)[:, None])
        targets[:, joint] += correction
        weights[on, joint] = WEIGHT
    return targets, weights


def ratio_window(fps: float) -> int:
    """Steps in the foot-skate ratio's averaging window: the odd number nearest to ``RATIO_SECONDS`` at `fps`."""
    return 2 * max(0, int(round((RATIO_SECONDS * fps - 1.0) / 2.0))) + 1


def centred_mean(values: np.ndarray, size: int) -> np.ndarray:
    """The mean of `values` [..., S] over `size` (odd) entries centred on each, zeros beyond the ends."""
    half = size // 2
    padded = np.pad(values, [(0, 0)] * (values.ndim - 1) + [(half + 1, half)])
    total = np.cumsum(padded, axis=-1)
    return (total[..., size:] - total[..., :-size]) / size


def skating_ratio(positions: np.ndarray, fps: float, height: float, lengths=None, floor: float = 0.0):
    """The GMD foot-skate ratio (module docstring) of motions [N, T, 21, 3] (per motion, [N]) or [T, 21, 3] (a float).

    `height`: the body height in the positions' units; `floor`: the ground's y; `lengths` [N]: the valid frames of
    each motion (all T when None), whose steps alone count. NaN for a motion of fewer than 2 frames.
    """
    p = np.asarray(positions, np.float64)
    single = p.ndim == 3
    p = p[None] if single else p
    n, frames = p.shape[:2]
    lengths = np.full(n, frames) if lengths is None else np.asarray(lengths, np.int64)
    toes = p[:, :, TOE_JOINTS]                                                      # [N, T, 2, 3]
    valid = np.arange(frames - 1)[None, :] < (lengths[:, None] - 1)                 # [N, T-1] steps
    speed = np.linalg.norm(np.diff(toes[..., [0, 2]], axis=1), axis=-1) * fps / height  # [N, T-1, 2]
    speed = np.where(valid[..., None], speed, 0.0)
    average = np.moveaxis(centred_mean(np.moveaxis(speed, 1, -1), ratio_window(fps)), -1, 1)
    low = (toes[..., 1] - floor) / height < RATIO_HEIGHT                           # [N, T, 2]
    skating = low[:, 1:] & low[:, :-1] & (speed > RATIO_SPEED) & (average > RATIO_SPEED) & valid[..., None]
    steps = lengths - 1
    ratio = np.where(steps > 0, skating.any(axis=-1).sum(axis=1) / np.maximum(steps, 1), np.nan)
    return float(ratio[0]) if single else ratio
