"""Which validation clips the learned features and the evaluators place in the wrong class.

    python research/feature_separation.py --ckpt runs/xia [--step 400]

For a trained run: the nearest-class-mean accuracy of the stylizer's style
features by style and content features by action (as train.py reports it,
over windows, and over clips by majority vote), then per validation clip the
predicted classes of its windows; the same
accuracy from hand-made window features (each alone, and all together); and,
where eval.py has trained the run's evaluators, which validation clips each
of them gets wrong. Prints; asserts nothing.
"""

import argparse
import json
import pathlib

import jax
import numpy as np
from common import class_means, nearest_class

from jaxstyle import inference
from jaxstyle.data import features
from jaxstyle.evaluation import evaluators
from jaxstyle.evaluation.config import eval_config
from jaxstyle.training.feature_eval import stylizer_features


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--step", type=int, default=None, help="checkpoint step (default: the latest)")
    args = parser.parse_args()
    run = inference.load_run(args.ckpt, args.step)
    ds = inference.load_dataset(run)
    train, val = ds.train_indices, ds.val_indices
    sf, cf = stylizer_features(run.graphdefs["stylizer"], run.params["stylizer"],
                               ds.motion(np.arange(ds.num_windows)), ds.mask)  # L2-normalised
    print(f"{args.ckpt} step {run.step}: {len(train)} training, {len(val)} validation windows")
    for what, f, labels, names in (("style features by style", sf, ds.style, ds.styles),
                                   ("content features by action", cf, ds.action, ds.actions)):
        f = f / np.linalg.norm(f, axis=1, keepdims=True)
        pred = nearest_class(f[val], class_means(f[train], labels[train]))
        lines, right = [], 0
        clips = np.unique(ds.window_clip[val])
        for c in clips:
            sel = ds.window_clip[val] == c
            votes = np.bincount(pred[sel], minlength=len(names))
            right += int(votes.argmax() == labels[val][sel][0])
            got = {names[p]: int(votes[p]) for p in np.flatnonzero(votes)}
            lines.append(f"  {ds.clip_names[c]:24s} {names[labels[val][sel][0]]:10s} -> {got}")
        print(f"\n{what}: nearest-class-mean accuracy {(pred == labels[val]).mean():.3f} over windows, "
              f"{right}/{len(clips)} clips by majority vote")
        print("\n".join(lines))
    print("\nhand-made features, nearest class mean by action (each alone, then all):")
    print("  " + ", ".join(f"{k} {v:.2f}" for k, v in
                          features.separability(ds.windows, ds.mask, ds.action, train, val).items()))
    metrics = pathlib.Path(args.ckpt) / "metrics.json"
    if not metrics.is_file():
        print("\n(no metrics.json: run eval.py --ckpt first to see the evaluators' errors)")
        return
    info = json.loads(metrics.read_text())["evaluators"]
    print("\nevaluators on the validation split:")
    for name, meta in info.items():
        ev = evaluators.load(name, pathlib.Path(meta["dir"]).parent, eval_config())
        if ev is None:
            print(f"  {name}: not found in {meta['dir']}")
            continue
        _, logits = ev.predict(ds.normalize(ds.windows[val]), ds.lengths[val], jax.random.key(0))
        labels = ds.style[val] if name.endswith("style") else ds.action[val]
        wrong = logits.argmax(-1) != labels
        clips = sorted({ds.clip_names[ds.window_clip[w]] for w in val[wrong]})
        print(f"  {name}: accuracy {1 - wrong.mean():.3f}; wrong windows from {clips}")


if __name__ == "__main__":
    main()
