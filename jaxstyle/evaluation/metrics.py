"""The paper's metrics (section 4.1.2), as Action2Motion and the ST-GCN evaluator define them.

* FID = |mu1 - mu2|^2 + Tr(S1 + S2 - 2 (S1 S2)^1/2), unbiased covariances, scipy sqrtm.
* Accuracy = share of samples whose predicted class is the target class.
* Diversity = mean distance of `pairs` random pairs (with replacement) of all samples.
* Multimodality = mean distance of `pairs` random same-class pairs per class, averaged over classes.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg


def fid(features_a: np.ndarray, features_b: np.ndarray) -> float:
    """Frechet distance between Gaussians fitted to features [N, F] and [M, F]."""
    a = np.asarray(features_a, np.float64)
    b = np.asarray(features_b, np.float64)
    if a.shape[0] < 2 or b.shape[0] < 2:
        raise ValueError("FID needs at least two samples on each side")
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root = scipy.linalg.sqrtm(cov_a @ cov_b)
    if not np.isfinite(root).all():
        eps = 1e-6 * np.eye(cov_a.shape[0])
        root = scipy.linalg.sqrtm((cov_a + eps) @ (cov_b + eps))
    if np.iscomplexobj(root):
        root = root.real
    return float(np.sum((mu_a - mu_b) ** 2) + np.trace(cov_a + cov_b - 2.0 * root))


def accuracy(logits_or_predictions: np.ndarray, labels: np.ndarray) -> float:
    """Top-1 accuracy; accepts logits [N, C] or predicted classes [N]."""
    pred = np.asarray(logits_or_predictions)
    if pred.ndim == 2:
        pred = pred.argmax(-1)
    return float(np.mean(pred == np.asarray(labels)))


def confusion(predictions: np.ndarray, labels: np.ndarray, classes: int) -> np.ndarray:
    """[classes, classes] counts: rows the true class, columns the predicted one."""
    out = np.zeros((classes, classes), np.int64)
    np.add.at(out, (np.asarray(labels), np.asarray(predictions)), 1)
    return out


def diversity(features: np.ndarray, rng: np.random.Generator, pairs: int = 200) -> float:
    """Mean Euclidean distance of `pairs` index pairs drawn uniformly with replacement."""
    n = features.shape[0]
    i, j = rng.integers(0, n, pairs), rng.integers(0, n, pairs)
    return float(np.linalg.norm(features[i] - features[j], axis=1).mean())


def multimodality(features: np.ndarray, labels: np.ndarray, rng: np.random.Generator,
                  pairs: int = 20) -> float:
    """Mean distance of `pairs` random pairs of distinct same-class samples, averaged over classes with 2+ samples."""
    per_class = []
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        if len(idx) < 2:
            continue
        first = rng.choice(idx, pairs)
        second = np.empty(pairs, dtype=idx.dtype)
        for k in range(pairs):  # rejection sampling of a different sample of the class
            other = first[k]
            while other == first[k]:
                other = rng.choice(idx)
            second[k] = other
        per_class.append(np.linalg.norm(features[first] - features[second], axis=1).mean())
    return float(np.mean(per_class)) if per_class else float("nan")
