"""A batch sampler that gives every anchor positives for both contrastive losses.

A batch is built from 2 x 2 squares: styles (s, s') x actions (a, a') give four windows, so each has a style
positive (same style, other action, hence another clip) and a content positive (same action, other style). Styles
are drawn uniformly; actions without data are never drawn. Batch ``step`` is a pure function of (seed, step), so a
resumed run sees the same batches.
"""

from __future__ import annotations

import itertools

import numpy as np

from jaxstyle.data.files import DataError


class BalancedSampler:
    """Window indices for batches of `batch_size` (a multiple of 4) from the given windows."""

    def __init__(self, indices: np.ndarray, style: np.ndarray, action: np.ndarray, batch_size: int,
                 seed: int = 0):
        indices = np.asarray(indices)
        if batch_size < 4 or batch_size % 4:
            raise DataError(f"the batch size must be a positive multiple of 4 for the balanced "
                            f"sampler (2 styles x 2 actions per group), got {batch_size}")
        if len(indices) < batch_size:
            raise DataError(f"cannot fill a batch of {batch_size} from {len(indices)} training windows; "
                            "lower --config.train.batch_size")
        self.batch_size = batch_size
        self.seed = seed
        self.cells: dict[tuple[int, int], np.ndarray] = {}
        for s, a in set(zip(style[indices].tolist(), action[indices].tolist())):
            self.cells[(s, a)] = indices[(style[indices] == s) & (action[indices] == a)]
        styles = sorted({s for s, _ in self.cells})
        actions = sorted({a for _, a in self.cells})
        # Every 2 x 2 square whose four cells all hold windows.
        self.squares = [(s1, s2, a1, a2) for s1, s2 in itertools.combinations(styles, 2)
                        for a1, a2 in itertools.combinations(actions, 2)
                        if all(c in self.cells for c in ((s1, a1), (s1, a2), (s2, a1), (s2, a2)))]
        if not self.squares:
            raise DataError("the training data cannot fill a balanced batch: it needs two styles that "
                            f"share two actions (styles {styles}, actions {actions})")
        by_style: dict[int, list[int]] = {}
        for k, (s1, s2, _, _) in enumerate(self.squares):
            by_style.setdefault(s1, []).append(k)
            by_style.setdefault(s2, []).append(k)
        self.by_style = {s: np.asarray(v) for s, v in by_style.items()}
        self.styles = np.asarray(sorted(by_style))

    def batch(self, step: int) -> np.ndarray:
        """Window indices [batch_size] of batch `step`."""
        rng = np.random.default_rng([self.seed, step])
        out = []
        for _ in range(self.batch_size // 4):
            style = rng.choice(self.styles)
            s1, s2, a1, a2 = self.squares[int(rng.choice(self.by_style[style]))]
            for cell in ((s1, a1), (s1, a2), (s2, a1), (s2, a2)):
                out.append(int(rng.choice(self.cells[cell])))
        return np.asarray(out)
