"""How well the learned features separate the validation split: nearest-class-mean accuracy.

Class means of the L2-normalised pooled features are taken over the training
windows; every validation window is assigned to the closest mean (on a large
dataset, over an evenly spaced subset of ``MAX_WINDOWS`` windows). Style
features (SF) are scored by style, content features (CF) by action.
"""

from __future__ import annotations

import functools

import jax
import numpy as np
from flax import nnx

from jaxstyle import losses
from jaxstyle.data import MotionDataset
from jaxstyle.data.features import nearest_class_mean_accuracy

# Feature separation is measured on at most this many windows (evenly spaced over the dataset), so that
# its cost stays bounded on a large dataset; smaller datasets are measured on every window.
MAX_WINDOWS = 16384


@functools.lru_cache(maxsize=8)
def _features_fn(graphdef: nnx.GraphDef):
    @jax.jit
    def features(params, x, m):
        model = nnx.merge(graphdef, params, copy=True)
        sf = losses.l2_normalize(model.pooled(model.style_features(x, m), m))
        cf = losses.l2_normalize(model.pooled(model.content_channels(model.content_features(x, m)), m))
        return sf, cf
    return features


def stylizer_features(graphdef, params, motion: np.ndarray, mask: np.ndarray,
                      batch: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """Pooled, normalised style and content features [N, D] of standardised windows [N, T, J, 3]."""
    fn = _features_fn(graphdef)
    sfs, cfs = [], []
    for start in range(0, motion.shape[0], batch):
        sf, cf = fn(params, motion[start:start + batch], mask[start:start + batch])
        sfs.append(np.asarray(sf))
        cfs.append(np.asarray(cf))
    return np.concatenate(sfs), np.concatenate(cfs)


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
