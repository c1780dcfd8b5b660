"""Mirror augmentation: a window reflected left-right, with the left and right joints swapped.

Windows are in the canonical frame (y up, the first frame facing +z), so the
body's lateral axis is x: a mirror negates x and exchanges every Left joint
with its Right counterpart (``skeleton.MIRROR``). Action and style labels
are unchanged by a mirror, so it doubles the training data the contrastive
losses see. Which windows of a batch are mirrored is a pure function of
(seed, step, slot), so a resumed run sees the same batches.
"""

from __future__ import annotations

import numpy as np

from jaxstyle import skeleton


def mirror(positions: np.ndarray) -> np.ndarray:
    """Positions [..., J, 3] reflected across the body's sagittal plane (x -> -x, left <-> right)."""
    out = np.asarray(positions)[..., list(skeleton.MIRROR), :].copy()
    out[..., 0] = -out[..., 0]
    return out


def mirror_flags(seed: int, step: int, count: int, probability: float) -> np.ndarray:
    """[count] bools: which windows of batch `step` are mirrored."""
    if not 0.0 <= probability <= 1.0:
        raise ValueError(f"config.train.mirror must be a probability in [0, 1], got {probability}")
    if probability == 0.0:
        return np.zeros(count, bool)
    rng = np.random.default_rng([seed, step, 7])
    return rng.random(count) < probability
