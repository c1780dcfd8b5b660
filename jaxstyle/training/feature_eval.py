"""How well the learned features separate the validation split: nearest-class-mean accuracy.

Class means of the L2-normalised pooled features are taken over the training
windows; every validation window is assigned to the closest mean. Style
features (SF) are scored by style, content features (CF) by action.
"""

from __future__ import annotations

import numpy as np

from jaxstyle import batching, losses
from jaxstyle.data import MotionDataset
from jaxstyle.data.features import nearest_class_mean_accuracy


def _normalized_features(model, x, m):
    sf = losses.l2_normalize(model.pooled(model.style_features(x, m), m))
    cf = losses.l2_normalize(model.pooled(model.content_features(x, m), m))
    return sf, cf


def stylizer_features(graphdef, params, motion: np.ndarray, mask: np.ndarray,
                      batch: int = batching.BATCH) -> tuple[np.ndarray, np.ndarray]:
    """Pooled, normalised style and content features [N, D] of standardised windows [N, T, J, 3].

    The windows go in near-equal batches of at most `batch` (one shape for a given N).
    """
    call = batching.bound(graphdef, _normalized_features, params)
    return batching.over_batches(call, motion, mask, size=batching.even_size(len(motion), batch))


def feature_separation(graphdef, params, ds: MotionDataset, motion: np.ndarray) -> dict[str, float]:
    """{'style_ncm', 'action_ncm'}: validation accuracy of style features by style, content features by action."""
    sf, cf = stylizer_features(graphdef, params, motion, ds.mask)
    train, val = ds.train_indices, ds.val_indices
    return {"style_ncm": nearest_class_mean_accuracy(sf, ds.style, train, val),
            "action_ncm": nearest_class_mean_accuracy(cf, ds.action, train, val)}
