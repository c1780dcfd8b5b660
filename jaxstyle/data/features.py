"""Hand-made summary features of motion windows, one number each: a baseline, and the check that the
synthetic classes are not separable by one number."""

from __future__ import annotations

import numpy as np

from jaxstyle import skeleton as sk


def _masked_mean(x, m):
    return (x * m).sum(1) / np.maximum(m.sum(1), 1)


def _masked_std(x, m):
    mu = _masked_mean(x, m)
    return np.sqrt(_masked_mean((x - mu[:, None]) ** 2, m))


def window_features(windows: np.ndarray, mask: np.ndarray) -> dict[str, np.ndarray]:
    """Named features [N] of windows [N, T, 21, 3] with masks [N, T]."""
    m = mask.astype(np.float64)
    root, head = windows[:, :, sk.ROOT], windows[:, :, sk.HEAD]
    lh, rh = windows[:, :, sk.model_index("LeftHand")], windows[:, :, sk.model_index("RightHand")]
    lf, rf = windows[:, :, sk.model_index("LeftFoot")], windows[:, :, sk.model_index("RightFoot")]
    step = np.linalg.norm(np.diff(root[..., [0, 2]], axis=1), axis=-1)
    return {
        "head height": _masked_mean(head[..., 1], m),
        "root height": _masked_mean(root[..., 1], m),
        "trunk lean": _masked_mean(head[..., 2] - root[..., 2], m),
        "bounce": _masked_std(root[..., 1], m),
        "arm swing": _masked_std(lh[..., 2] - root[..., 2], m) + _masked_std(rh[..., 2] - root[..., 2], m),
        "hand height": _masked_mean(lh[..., 1] + rh[..., 1], m),
        "hand spread": _masked_mean(np.abs(lh[..., 0] - rh[..., 0]), m),
        "speed": (step * m[:, 1:]).sum(1) / np.maximum(m[:, 1:].sum(1), 1),
        "foot spread": _masked_mean(np.abs(lf[..., 0] - rf[..., 0]), m),
        "crouch": _masked_mean(root[..., 1] - 0.5 * (lf[..., 1] + rf[..., 1]), m),
        "sway": _masked_std(root[..., 0], m),
    }


def nearest_class_mean_accuracy(x: np.ndarray, labels: np.ndarray, train: np.ndarray,
                                test: np.ndarray) -> float:
    """Accuracy on `test` of assigning each row of x [N, D] to the closest class mean of `train`."""
    classes = np.unique(labels[train])
    means = np.stack([x[train][labels[train] == c].mean(0) for c in classes])
    d = ((x[test][:, None, :] - means[None]) ** 2).sum(-1)
    return float((classes[d.argmin(1)] == labels[test]).mean())


def separability(windows, mask, labels, train, test) -> dict[str, float]:
    """Nearest-class-mean accuracy of each single feature, and of all features together ("all")."""
    feats = window_features(windows, mask)
    x = np.stack(list(feats.values()), 1)
    x = (x - x[train].mean(0)) / (x[train].std(0) + 1e-9)
    out = {name: nearest_class_mean_accuracy(x[:, k:k + 1], labels, train, test)
           for k, name in enumerate(feats)}
    out["all"] = nearest_class_mean_accuracy(x, labels, train, test)
    return out
