"""The paper's metrics (section 4.1.2), as Action2Motion and the ST-GCN evaluator define them.

FID = |mu1 - mu2|^2 + Tr(S1 + S2 - 2 (S1 S2)^1/2), unbiased covariances, scipy sqrtm. With no more samples than
feature dimensions a covariance is singular and the figure is ``Unavailable``; an imaginary part of the root above
``IMAG_TOLERANCE`` (relative to its largest real entry) raises ``FrechetError``, never dropped.

KID (Binkowski et al. 2018, "Demystifying MMD GANs") = the unbiased estimate of the squared maximum mean discrepancy
with the cubic polynomial kernel k(x, y) = (x.y / d + 1)^3 on the same d-dimensional features:
mean of k(a_i, a_j) over i != j + mean of k(b_i, b_j) over i != j - 2 mean of k(a_i, b_j) over all i, j.
Unlike FID it has no bias at small N (its expectation is the population MMD^2, 0 for one distribution; a single
estimate can be negative), so it is given where FID cannot be estimated. Binkowski et al. average it over random
subsets of 1000 samples; our sets are smaller, and it is computed once on each replication's whole sets. Its
scale follows the features' (the kernel cubes their scaled dot products), so it compares within one evaluator set.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import scipy.linalg

IMAG_TOLERANCE = 1e-6


@dataclasses.dataclass(frozen=True)
class Unavailable:
    """A figure that cannot be estimated (or whose computation failed), with the reason."""

    reason: str


class FrechetError(ValueError):
    """The Frechet distance's matrix square root is not real within the tolerance."""


def fid(features_a: np.ndarray, features_b: np.ndarray) -> float | Unavailable:
    """Frechet distance between Gaussians fitted to features [N, F] and [M, F], or Unavailable."""
    a = np.asarray(features_a, np.float64)
    b = np.asarray(features_b, np.float64)
    if a.shape[0] < 2 or b.shape[0] < 2:
        raise ValueError("FID needs at least two samples on each side")
    dims, fewest = a.shape[1], min(a.shape[0], b.shape[0])
    if fewest <= dims:  # rank(covariance) <= samples - 1 < dims: singular
        return Unavailable(f"{fewest} samples {'<' if fewest < dims else '='} {dims} dims")
    mu_a, mu_b = a.mean(0), b.mean(0)
    cov_a, cov_b = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    root = scipy.linalg.sqrtm(cov_a @ cov_b)
    if not np.isfinite(root).all():  # a covariance singular in spite of enough samples (constant features)
        eps = 1e-6 * np.eye(dims)
        root = scipy.linalg.sqrtm((cov_a + eps) @ (cov_b + eps))
    if np.iscomplexobj(root):
        imag = float(np.abs(root.imag).max())
        scale = max(float(np.abs(root.real).max()), 1e-300)
        if imag > IMAG_TOLERANCE * scale:
            raise FrechetError(f"the covariance product's square root has an imaginary part "
                               f"{imag:.3g} ({imag / scale:.2g} of its largest real entry, tolerance "
                               f"{IMAG_TOLERANCE:g})")
        root = root.real
    value = float(np.sum((mu_a - mu_b) ** 2) + np.trace(cov_a + cov_b - 2.0 * root))
    spread = float(np.trace(cov_a) + np.trace(cov_b))
    if value < -IMAG_TOLERANCE * spread:
        raise FrechetError(f"the distance came out negative ({value:.3g}), beyond rounding of the spread {spread:.3g}")
    return max(value, 0.0)  # a negative within rounding (identical distributions) is zero


def frechet_or_unavailable(features_a: np.ndarray, features_b: np.ndarray) -> float | Unavailable:
    """`fid`, with a FrechetError turned into an Unavailable that names it (one failed replication)."""
    try:
        return fid(features_a, features_b)
    except FrechetError as e:
        return Unavailable(f"failed: {e}")


def kid(features_a: np.ndarray, features_b: np.ndarray) -> float | Unavailable:
    """The unbiased MMD^2 estimate with the cubic polynomial kernel (module docstring) of features [N, F] and
    [M, F]; Unavailable with fewer than 2 samples on a side."""
    a = np.asarray(features_a, np.float64)
    b = np.asarray(features_b, np.float64)
    m, n = a.shape[0], b.shape[0]
    if min(m, n) < 2:
        return Unavailable(f"{min(m, n)} sample(s) on a side; KID needs 2")
    dims = a.shape[1]

    def kernel(x, y):
        return (x @ y.T / dims + 1.0) ** 3

    k_aa, k_bb = kernel(a, a), kernel(b, b)
    within_a = (k_aa.sum() - np.trace(k_aa)) / (m * (m - 1))
    within_b = (k_bb.sum() - np.trace(k_bb)) / (n * (n - 1))
    return float(within_a + within_b - 2.0 * kernel(a, b).mean())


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
    """Action2Motion's multimodality of features [N, F] with class labels [N].

    Per class, the mean distance of `pairs` pairs whose members are drawn independently (a pair may be one sample
    twice, as in Action2Motion), averaged over the classes present in `labels`: Action2Motion averages over every
    label and would loop forever on a label with no sample.
    """
    per_class = []
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        first, second = rng.choice(idx, pairs), rng.choice(idx, pairs)
        per_class.append(np.linalg.norm(features[first] - features[second], axis=1).mean())
    return float(np.mean(per_class)) if per_class else float("nan")
