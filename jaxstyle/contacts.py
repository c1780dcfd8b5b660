"""Foot contacts of a motion, the foot skate of a motion during them, and IK targets that plant the feet.

Positions are [F, 21, 3] model joints, y up. A foot joint (``skeleton.FOOT_JOINTS``) is in contact where it is both
low (within ``HEIGHT`` of its lowest 5 % of frames) and slow (under ``SPEED``), in skeleton heights.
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
