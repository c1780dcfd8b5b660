"""What the research probes share: loading a run, the evaluation's context, nearest class means, ground-truth pairs.

Not a probe itself. ``python research/X.py`` puts research/ on sys.path, so each
probe imports it as ``common``; jaxstyle is imported as installed (``pip install -e .``).
"""

from __future__ import annotations

import numpy as np

from jaxstyle import inference
from jaxstyle.evaluation import evaluators, protocol, runner
from jaxstyle.training import state

BUNDLED = "bundled"  # --ckpt bundled: the model that ships in jaxstyle/pretrained


def load_ckpt(ckpt: str, branches=None) -> inference.Run:
    """The run of a --ckpt value: a run directory, or BUNDLED for the shipped model (`branches` of it only)."""
    return inference.load_pretrained(branches=branches) if ckpt == BUNDLED else inference.load_run(ckpt)


def evaluation_context(run: inference.Run, ds, cfg, evaluators_dir: str | None = None) -> protocol.Context:
    """eval.py's protocol context of a run: its evaluators from the cache (trained there first if missing)."""
    folder = runner.evaluators_directory(run, ds, cfg, evaluators_dir=evaluators_dir)
    return protocol.Context(run, ds, evaluators.get_evaluators(ds, cfg, folder, False), cfg)


def classifier_predictions(run: inference.Run, ds, windows: np.ndarray) -> np.ndarray:
    """A prototype-code run's style classifier: the style of each of the dataset's `windows` (argmax of its logits)."""
    model = state.merge(run.graphdefs["stylizer"], run.params["stylizer"])
    x, m = ds.normalize(ds.windows[windows]), ds.mask[windows]
    return np.asarray(model.style_code.logits(model.style_features(x, m), m)).argmax(-1)


def class_means(x: np.ndarray, labels: np.ndarray) -> dict[int, np.ndarray]:
    """{class: mean row of x [N, D]} over the classes in `labels`."""
    return {int(c): x[labels == c].mean(0) for c in np.unique(labels)}


def nearest_class(x: np.ndarray, means: dict[int, np.ndarray]) -> np.ndarray:
    """The class of the closest mean (squared distance) for each row of x [N, D]."""
    classes = sorted(means)
    centres = np.stack([means[c] for c in classes])
    return np.asarray(classes)[((x[:, None] - centres[None]) ** 2).sum(-1).argmin(1)]


def ground_truth_pairs(ds, pool: np.ndarray, rng: np.random.Generator, count: int = 300):
    """Synthetic data: (content, reference, ground truth) window indices within `pool`.

    Up to `count` contents, each with a random other style as target, a reference of that style
    from another content, and the window of the same content, target style and start (the truth).
    """
    lookup = {(int(ds.clip_group[ds.window_clip[w]]), int(ds.style[w]), int(ds.window_start[w])): w for w in pool}
    out = []
    for c in rng.choice(pool, min(count, len(pool)), replace=False):
        group = int(ds.clip_group[ds.window_clip[c]])
        target = int(rng.choice([s for s in range(len(ds.styles)) if s != ds.style[c]]))
        gt = lookup.get((group, target, int(ds.window_start[c])))
        refs = pool[(ds.style[pool] == target) & (ds.clip_group[ds.window_clip[pool]] != group)]
        if gt is not None and len(refs):
            out.append((c, rng.choice(refs), gt))
    return map(np.asarray, zip(*out))


def error_parts(a: np.ndarray, gt: np.ndarray, mask: np.ndarray) -> str:
    """Mean per-joint error of windows `a` against `gt` [N, T, J, 3] over `mask`, split into the root's
    position (its ground path x/z and its height) and the pose relative to the root."""
    f = lambda e: float((e * mask).sum() / mask.sum())  # noqa: E731
    full = np.linalg.norm(a - gt, axis=-1).mean(-1)
    root = np.linalg.norm(a[..., 0, :] - gt[..., 0, :], axis=-1)
    ground = np.linalg.norm(a[..., 0, ::2] - gt[..., 0, ::2], axis=-1)
    height = np.abs(a[..., 0, 1] - gt[..., 0, 1])
    pose = np.linalg.norm((a - a[..., :1, :]) - (gt - gt[..., :1, :]), axis=-1).mean(-1)
    return (f"error {f(full):.2f} (root {f(root):.2f} [x/z {f(ground):.2f}, height {f(height):.2f}], "
            f"pose {f(pose):.2f})")
