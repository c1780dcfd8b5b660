"""A prototype-code run's per-style codes refitted after training by ``transfer.adapt``'s fit, against the codes as
trained: Table 2 (reading the reference, and the style named), overall and by content action.

    python research/refit_codes.py --ckpt runs/sty-s0 --evaluators DIR [--replications 5] [--windows 64]

Each style's code is refitted on up to --windows of its training windows (evenly spaced), the network held fixed:
the code that rebuilds them from their own content features and from their content restyled into each trained style
in turn (``transfer.fit_windows``). The prototype classifier still weighs the codes when the reference is read.
"""

from __future__ import annotations

import argparse
import copy
import dataclasses

import jax.numpy as jnp
import numpy as np
from flax import nnx

from jaxstyle import inference, transfer
from jaxstyle.evaluation import report, runner
from jaxstyle.evaluation.config import eval_config


def refitted(run: inference.Run, ds, windows: int) -> tuple[inference.Run, list[tuple[str, tuple]]]:
    """A copy of `run` whose style table holds each trained style's code fitted on its training windows."""
    table = np.array(run.params["stylizer"]["style_code"]["table"][...])
    fits = []
    for name in run.trained_styles:
        s = run.styles.index(name)
        pool = ds.train_indices[ds.style[ds.train_indices] == s]
        pick = pool[np.linspace(0, len(pool) - 1, min(windows, len(pool))).round().astype(int)]
        table[s], losses = transfer.fit_windows(run, ds.normalize(ds.windows[pick]), ds.mask[pick])
        fits.append((name, losses))
    params = dict(run.params)
    params["stylizer"] = copy.deepcopy(run.params["stylizer"])
    params["stylizer"]["style_code"]["table"] = nnx.Param(jnp.asarray(table))
    return dataclasses.replace(run, params=params), fits


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ckpt", required=True)
    ap.add_argument("--evaluators", default=None, help="evaluator folder (default: the run's split's)")
    ap.add_argument("--replications", type=int, default=5)
    ap.add_argument("--windows", type=int, default=64, help="training windows per style fitted")
    args = ap.parse_args()
    cfg = eval_config()
    cfg.replications = args.replications
    run = inference.load_run(args.ckpt, weights=cfg.weights)
    ds = inference.load_dataset(run)
    new, fits = refitted(run, ds, args.windows)
    for name, (first, last) in fits:
        print(f"{name}: fit loss {first:.4f} -> {last:.4f}", flush=True)
    for label, r in (("as trained", run), ("refitted", new)):
        results = runner.evaluate(args.ckpt, cfg, evaluators_dir=args.evaluators, progress=False, write=False, run=r)
        print(f"\n== {args.ckpt}: codes {label}")
        print(report.tables(results), flush=True)


if __name__ == "__main__":
    main()
