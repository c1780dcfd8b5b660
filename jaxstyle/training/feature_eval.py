"""How well the learned features separate the validation split: nearest-class-mean accuracy, with class
means of the training windows' pooled, L2-normalised features."""

from __future__ import annotations

import numpy as np

from jaxstyle import batching, losses
from jaxstyle.data import MotionDataset
from jaxstyle.data.features import nearest_class_mean_accuracy

# Feature separation is measured on at most this many windows (evenly spaced over the dataset), so that
# its cost stays bounded on a large dataset; smaller datasets are measured on every window.
MAX_WINDOWS = 16384


def _normalized_features(model, x, m):
    sf = losses.l2_normalize(model.pooled(model.style_features(x, m), m))
    cf = losses.l2_normalize(model.pooled(model.content_channels(model.content_features(x, m)), m))
    return sf, cf


def stylizer_features(graphdef, params, motion: np.ndarray, mask: np.ndarray,
                      batch: int = batching.BATCH) -> tuple[np.ndarray, np.ndarray]:
    """Pooled, normalised style and content features [N, D] of standardised windows [N, T, J, 3], in
    near-equal batches of at most `batch` (one shape for a given N)."""
    call = batching.bound(graphdef, _normalized_features, params)
    return batching.over_batches(call, motion, mask, size=batching.even_size(len(motion), batch))


def evaluation_windows(count: int, limit: int = MAX_WINDOWS) -> np.ndarray:
    """The windows feature separation is measured on: all of them, or `limit` evenly spaced ones."""
    if count <= limit:
        return np.arange(count)
    return np.unique(np.linspace(0, count - 1, limit).round().astype(np.int64))


def feature_separation(graphdef, params, ds: MotionDataset, batch: int = 256) -> dict[str, float]:
    """{'style_ncm', 'action_ncm'}: validation accuracy of style features by style, content features by action."""
    chosen = evaluation_windows(ds.num_windows)
    parts = [stylizer_features(graphdef, params, ds.motion(idx), ds.mask[idx], batch)
             for idx in np.array_split(chosen, range(batch, len(chosen), batch))]
    sf, cf = (np.concatenate(p) for p in zip(*parts))
    is_val = ds.window_is_val[chosen]
    train, val = np.flatnonzero(~is_val), np.flatnonzero(is_val)
    return {"style_ncm": nearest_class_mean_accuracy(sf, ds.style[chosen], train, val),
            "action_ncm": nearest_class_mean_accuracy(cf, ds.action[chosen], train, val)}
