"""Where a prototype-code run loses transfer SRA: the injector, or the classifier that picks the code.

    python research/prototype_codes.py --ckpt runs/disentangle [--ckpt runs/xia-proto-seed1 ...]
    python research/prototype_codes.py --ckpt bundled --evaluators DIR   # the shipped model, given evaluators

For runs trained with model.style_pool "prototype" (the bundled restyling
model's code): the style code of a reference is the style table mixed by a
linear classifier's probabilities of that reference. This prints, per run and
for one replication of the evaluation's transfer pairs (eval.py's Table 2 on
the validation split, with the run's cached evaluators):

* the classifier's accuracy on the validation windows, and on the references
  the pairs actually use (each target style draws its references from that
  style's validation windows, so a style with one validation window puts the
  same reference into every one of its pairs), and how many of those lone
  windows it gets right, next to the ST-GCN style evaluator on the same windows
  (a network of its own, trained on the same split);
* transfer CRA and SRA with the code of the paper's protocol (the classifier's
  mixture), and with the table row of each reference's own style label instead
  (eval.py's "style named" row: what the injector does when the code is right;
  the label-conditioned bound is trained to use exactly such a row).

A run with another style code prints only its eval.py figures. Prints figures
only; it asserts nothing.
"""

import argparse

import jax
import numpy as np
from common import classifier_predictions, evaluation_context, load_ckpt

from jaxstyle import inference
from jaxstyle.evaluation import config as eval_config
from jaxstyle.evaluation import protocol


def measure(ckpt: str, cfg, replication: int, evaluators_dir: str | None = None) -> dict:
    run = load_ckpt(ckpt)
    ds = inference.load_dataset(run, None, None)
    ctx = evaluation_context(run, ds, cfg, evaluators_dir)
    res, _ = protocol.transfer_replication(ctx, replication)
    row = {"mixture": (res["model"]["cra"], res["model"]["sra"])}
    if not protocol.has_named_row(run):
        return row
    val = ds.val_indices
    predicted = dict(zip(val.tolist(), classifier_predictions(run, ds, val).tolist()))
    _, refs, _ = protocol.transfer_pairs(ds, np.random.default_rng(1000 + replication), int(cfg.transfer_contents))
    row["classifier_val"] = float(np.mean([predicted[int(w)] == ds.style[w] for w in val]))
    row["classifier_refs"] = float(np.mean([predicted[int(w)] == ds.style[w] for w in refs]))
    row["val_windows_per_style"] = np.bincount(ds.style[val], minlength=len(ds.styles)).tolist()
    lone = [int(w) for w in val if row["val_windows_per_style"][ds.style[w]] == 1]
    row["lone_right"] = [ds.styles[ds.style[w]] for w in lone if predicted[w] == ds.style[w]]
    row["lone"] = len(lone)
    _, logits = ctx.predict("stgcn_style", ctx.motion(np.asarray(lone)), ds.lengths[lone], jax.random.key(0))
    row["lone_evaluator_right"] = [ds.styles[ds.style[w]] for w, c in zip(lone, logits.argmax(-1)) if c == ds.style[w]]
    row["label_row"] = (res["named"]["cra"], res["named"]["sra"])  # eval.py's "style named" row
    return row


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ckpt", action="append", required=True,
                        help="run directory, or 'bundled' for the shipped model (repeatable)")
    parser.add_argument("--replication", type=int, default=0)
    parser.add_argument("--evaluators", default=None,
                        help="folder of trained evaluators (default: the run's split's folder in the cache)")
    args = parser.parse_args()
    cfg = eval_config.eval_config()
    print("run | classifier right: val windows, pairs' references | CRA / SRA %: classifier's code, "
          "reference's label row")
    for ckpt in args.ckpt:
        row = measure(ckpt, cfg, args.replication, args.evaluators)
        cra, sra = row["mixture"]
        text = f"{ckpt} | "
        if "label_row" in row:
            text += f"{row['classifier_val']:.0%}, {row['classifier_refs']:.1%} | "
            text += f"{100 * cra:.2f} / {100 * sra:.2f}, {100 * row['label_row'][0]:.2f} / {100 * row['label_row'][1]:.2f}"
            text += (f"  (validation windows per style {row['val_windows_per_style']}; lone windows right: "
                     f"{len(row['lone_right'])} of {row['lone']} {row['lone_right']}, the style evaluator "
                     f"{len(row['lone_evaluator_right'])} of {row['lone']} {row['lone_evaluator_right']})")
        else:
            text += f"- | {100 * cra:.2f} / {100 * sra:.2f} (not a prototype code)"
        print(text, flush=True)


if __name__ == "__main__":
    main()
