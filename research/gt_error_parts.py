"""Synthetic runs: the ground-truth transfer error split into the root's position and the root-relative pose.

    python research/gt_error_parts.py --ckpt runs/disentangle-synthetic [--ckpt runs/ablation-full] [--train]
    python research/gt_error_parts.py --ckpt runs/bound-6000 --step 1000 --step 3000 --step 6000   # a learning curve
    python research/gt_error_parts.py --ckpt RUN --weights average --weights last   # a train.ema run, both weights

For 300 validation windows (or training windows with --train; seed 0), each
restyled with a reference of another content in a random other style, the
mean per-joint error against the true rendering of the same content in that
style (file units), and its two parts: the root's position error and the
error of the pose relative to the root; the root's error is split again into
its path on the ground (x/z) and its height. The same for leaving the content
unchanged. Then, per action, how far the root travels over the window (content,
truth, result) and how well the result's change of travel follows the truth's;
and the foot skate (``jaxstyle.contacts``: mean horizontal speed of a foot
joint while the content's foot is planted, % of the skeleton height per second)
of the content and of the result. For a run with a learned code per style
(``model.style_pool="prototype"``), also the error split by whether its style
classifier names each reference's style, and the error with each reference's
label row of the code table in place of the classifier's mixture (what a
perfect classifier would give). Prints its figures; asserts nothing.
"""

import argparse
import sys

import numpy as np
from common import classifier_predictions, error_parts, ground_truth_pairs

from jaxstyle import contacts, inference
from jaxstyle.evaluation import protocol


def travel_by_action(ds, content, windows, truth, out, n_content, n_truth):
    last = np.minimum(n_content, n_truth) - 1
    rows = np.arange(len(content))
    tc, tg, to = (np.linalg.norm(a[rows, last, 0, ::2], axis=-1) for a in (windows, truth, out))
    for a, name in enumerate(ds.actions):
        sel = ds.action[content] == a
        if sel.sum() < 3:
            continue
        corr = np.corrcoef(to[sel] - tc[sel], tg[sel] - tc[sel])[0, 1]
        print(f"  {name:9s} {sel.sum():3d} windows: root travel content {tc[sel].mean():5.2f}, truth "
              f"{tg[sel].mean():5.2f}, result {to[sel].mean():5.2f}; end-point error content "
              f"{np.abs(tg[sel] - tc[sel]).mean():4.2f}, result {np.abs(to[sel] - tg[sel]).mean():4.2f}; "
              f"corr(result - content, truth - content) {corr:.2f}")


def skate(ds, windows, motion, content) -> float:
    values = []
    for w, m, n in zip(windows, motion, ds.lengths[content]):
        v = contacts.skate(m[:n], contacts.detect(w[:n], ds.spec.fps, ds.height), ds.spec.fps)
        if np.isfinite(v):
            values.append(100.0 * v / ds.height)
    return float(np.mean(values)) if values else float("nan")


def by_classifier(run, ds, content, ref, truth, mask, cf, out):
    """Prototype-code runs: the error where the classifier is right and wrong, and with the label rows."""
    right = classifier_predictions(run, ds, ref) == ds.style[ref]
    named = run.denormalize(run.inject_features(cf, run.style_code(None, labels=ds.style[ref]), ds.mask[content]))
    print(f"  style classifier right for {right.mean():.1%} of the references")
    for name, result in (("classifier's code", out), ("reference's label row", named)):
        for part, sel in (("all", np.ones_like(right)), ("classifier right", right), ("classifier wrong", ~right)):
            if sel.any():
                print(f"  {name}, {part} ({sel.sum()}): {error_parts(result[sel], truth[sel], mask[sel])}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", action="append", required=True)
    parser.add_argument("--train", action="store_true", help="use training windows instead of validation")
    parser.add_argument("--step", action="append", type=int,
                        help="checkpoint step to measure (repeatable; default: each run's latest)")
    parser.add_argument("--weights", action="append", choices=inference.WEIGHTS,
                        help="the running average (train.ema) or the step's own weights (repeatable; default average)")
    args = parser.parse_args()
    for ckpt, step, weights in ((c, s, w) for c in args.ckpt for s in (args.step or [None])
                                for w in (args.weights or ["average"])):
        run = inference.load_run(ckpt, step, weights)
        ds = inference.load_dataset(run)
        if ds.spec.dataset != "synthetic":
            sys.exit(f"{ckpt}: ground truth exists only for synthetic runs")
        content, ref, gt = ground_truth_pairs(ds, ds.train_indices if args.train else ds.val_indices,
                                              np.random.default_rng(0))
        code = run.style_code(ds.motion(ref), ds.mask[ref], ds.style[ref])
        cf = run.content_features(ds.motion(content), ds.mask[content])
        out = run.denormalize(run.inject_features(cf, code, ds.mask[content]))
        mask = ds.mask[content] & ds.mask[gt]
        truth = ds.windows[gt]
        windows = ds.windows[content]
        print(f"{ckpt} (step {run.step}, {run.weights} weights): transfer {error_parts(out, truth, mask)}; "
              f"content unchanged {error_parts(windows, truth, mask)}")
        travel_by_action(ds, content, windows, truth, out, ds.mask[content].sum(1), ds.mask[gt].sum(1))
        print(f"  foot skate (% height/s): content {skate(ds, windows, windows, content):.2f}, "
              f"result {skate(ds, windows, out, content):.2f}")
        if protocol.has_named_row(run):
            by_classifier(run, ds, content, ref, truth, mask, cf, out)


if __name__ == "__main__":
    main()
