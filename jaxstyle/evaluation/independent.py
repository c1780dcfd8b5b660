"""A check of motions that shares nothing with training or with the evaluator networks.

- ``HandJudge``: nearest-class-mean classifiers on standardised hand-made features (posture, lean, root speed and
  bounce, arm swing, knee and elbow bends, foot heights), fitted on real windows. No learned weights, no features of
  the project's networks.
- ``physical``: per window, how the body meets the ground and moves: the lift (the lowest joint's height above the
  window's own lowest point, averaged over frames), the foot skate during the window's own contacts
  (``contacts``), the root's bounce (standard deviation of its height) and its speed on the ground.

All lengths are in body heights (``height``: the standing height of the real windows), speeds per second.
"""

from __future__ import annotations

import numpy as np

from jaxstyle import contacts, skeleton
from jaxstyle.data import features

PHYSICAL = ("lift", "skate", "bounce", "speed")

_KNEES = [tuple(skeleton.model_index(side + n) for n in ("UpLeg", "Leg", "Foot")) for side in ("Left", "Right")]
_ELBOWS = [tuple(skeleton.model_index(side + n) for n in ("Arm", "ForeArm", "Hand")) for side in ("Left", "Right")]
_FEET = np.asarray(skeleton.FOOT_JOINTS)


def _masked(x: np.ndarray, m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Mean and standard deviation over frames [N, T] -> [N] of the valid frames."""
    n = np.maximum(m.sum(1), 1)
    mean = (x * m).sum(1) / n
    return mean, np.sqrt((((x - mean[:, None]) ** 2) * m).sum(1) / n)


def _bend(windows: np.ndarray, joints: tuple[int, int, int]) -> np.ndarray:
    """The angle [N, T] in radians between the two bones at the middle joint (0: straight)."""
    a, b, c = (windows[:, :, j] for j in joints)
    u, v = a - b, c - b
    cosine = (u * v).sum(-1) / np.maximum(np.linalg.norm(u, axis=-1) * np.linalg.norm(v, axis=-1), 1e-12)
    return np.pi - np.arccos(np.clip(cosine, -1.0, 1.0))


def hand_features(windows: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Hand-made features [N, D] of placed windows [N, T, 21, 3] with masks [N, T]."""
    m = mask.astype(np.float64)
    columns = list(features.window_features(windows, mask).values())
    for chain in _KNEES + _ELBOWS:
        columns.extend(_masked(_bend(windows, chain), m))
    feet = windows[:, :, _FEET, 1]
    low = np.where(mask[..., None], feet, np.inf).min(axis=(1, 2))
    columns.extend(_masked(feet.max(-1) - low[:, None], m))
    return np.stack(columns, 1)


class HandJudge:
    """Nearest-class-mean classifier on standardised ``hand_features``, fitted on real windows."""

    def __init__(self, windows: np.ndarray, mask: np.ndarray, labels: np.ndarray):
        x = hand_features(windows, mask)
        self.mean, self.std = x.mean(0), x.std(0) + 1e-9
        z = (x - self.mean) / self.std
        self.classes = np.unique(labels)
        self.centres = np.stack([z[labels == c].mean(0) for c in self.classes])

    def predict(self, windows: np.ndarray, mask: np.ndarray) -> np.ndarray:
        """The class [N] of each window."""
        z = (hand_features(windows, mask) - self.mean) / self.std
        return self.classes[((z[:, None] - self.centres[None]) ** 2).sum(-1).argmin(1)]


def physical(windows: np.ndarray, mask: np.ndarray, fps: float, height: float) -> dict[str, np.ndarray]:
    """Per window [N]: lift, skate (NaN without a contact), bounce and speed, in body heights (per second)."""
    out = {name: np.full(len(windows), np.nan) for name in PHYSICAL}
    for i, (w, m) in enumerate(zip(np.asarray(windows, np.float64), np.asarray(mask, bool))):
        w = w[m]
        if len(w) < 2:
            continue
        lowest = w[..., 1].min(axis=1)
        out["lift"][i] = (lowest - lowest.min()).mean() / height
        out["skate"][i] = contacts.skate(w, contacts.detect(w, fps, height), fps) / height
        out["bounce"][i] = w[:, skeleton.ROOT, 1].std() / height
        steps = np.linalg.norm(np.diff(w[:, skeleton.ROOT][:, [0, 2]], axis=0), axis=-1)
        out["speed"][i] = steps.mean() * fps / height
    return out
