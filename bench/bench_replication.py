"""How long one replication of the evaluation protocol takes, by stage, with the batch sizes it uses and with
every call padded to the full batch (``batching.BATCH`` rows, the protocol's sizes before bucketing), or
(``--against no-keeping``) with nothing kept between replications (``protocol.Context.per_window``).

    python bench/bench_replication.py --ckpt runs/disentangle [--replications 3] [--against no-keeping]

Needs the run's evaluators in the cache (``python eval.py --ckpt DIR`` trains and keeps them). The two
settings take turns, replication by replication, in one process; the first replication of each is the
compiling one and is printed apart. It also checks that both settings give the same transfer predictions.
Prints its figures; asserts nothing.
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import os
import time

import jax
import numpy as np

from jaxstyle import batching, inference
from jaxstyle.evaluation import evaluators as evaluators_lib
from jaxstyle.evaluation import protocol, runner
from jaxstyle.evaluation.config import eval_config

_BUCKETED = batching.over_batches


def _full_batches(call, *arrays, size=None, key=None):
    del size  # every call in full batches, whatever size the protocol asks for
    return _BUCKETED(call, *arrays, size=batching.BATCH, key=key)


class _NoKeeping:
    """The protocol with nothing kept between replications: every window computed where it is used."""

    def __enter__(self):
        self.saved, protocol.KEEP_BYTES = protocol.KEEP_BYTES, -1

    def __exit__(self, *exc):
        protocol.KEEP_BYTES = self.saved


class _FullBatches:
    def __enter__(self):
        batching.over_batches = _full_batches

    def __exit__(self, *exc):
        batching.over_batches = _BUCKETED


def _context(ckpt: str) -> protocol.Context:
    cfg = eval_config()
    run = inference.load_run(ckpt)
    ds = inference.load_dataset(run, None, None)
    directory = runner.evaluators_directory(run, ds, cfg)
    missing = [name for name in evaluators_lib.KINDS if not (directory / name).is_dir()]
    if missing:
        raise SystemExit(f"error: no cached evaluators {', '.join(missing)} in {directory}; "
                         f"run python eval.py --ckpt {ckpt} first")
    return protocol.Context(run, ds, evaluators_lib.get_evaluators(ds, cfg, directory, False), cfg)


def _replication(ctx: protocol.Context, r: int) -> tuple[dict[str, float], np.ndarray]:
    """Seconds of each half of replication `r`, and its transfer predictions (CRA's, then SRA's)."""
    seconds, preds = {}, np.zeros(0, np.int64)
    start = time.perf_counter()
    if ctx.run.has("generator"):
        protocol.generation_replication(ctx, r)
    seconds["generation"] = time.perf_counter() - start
    start = time.perf_counter()
    if ctx.run.has("stylizer"):
        _, found = protocol.transfer_replication(ctx, r)
        preds = np.concatenate([found["cra_pred"], found["sra_pred"]])
    seconds["transfer"] = time.perf_counter() - start
    return seconds, preds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--ckpt", required=True)
    parser.add_argument("--replications", type=int, default=3)
    parser.add_argument("--against", choices=("full-batches", "no-keeping"), default="full-batches")
    args = parser.parse_args()
    # Each setting keeps its own windows (its own context); the jitted calls are shared.
    settings = {"as is": (_context(args.ckpt), contextlib.nullcontext),
                args.against: (_context(args.ckpt), _FullBatches if args.against == "full-batches" else _NoKeeping)}
    times: dict[str, list[dict[str, float]]] = collections.defaultdict(list)
    same = True
    for r in range(args.replications):
        preds = {}
        for name, (ctx, setting) in settings.items():
            with setting():
                seconds, preds[name] = _replication(ctx, r)
            times[name].append(seconds)
        same &= bool(np.array_equal(*preds.values()))
    ctx = settings["as is"][0]
    print(f"{args.ckpt}: {len(ctx.ds.val_indices)} validation windows, "
          f"{protocol.generation_sample_count(ctx.ds, ctx.cfg)} generated per replication; "
          f"load {os.getloadavg()[0]:.1f}; {jax.devices()[0].device_kind}")
    totals = {}
    for name, rows in times.items():
        first, rest = rows[0], rows[1:] or rows  # the first replication compiles
        mean = {k: float(np.mean([row[k] for row in rest])) for k in first}
        totals[name] = sum(mean.values())
        print(f"  {name:13s} first (compiles) {sum(first.values()):6.1f} s; then "
              + ", ".join(f"{k} {v:.1f} s" for k, v in mean.items()) + f", total {totals[name]:.1f} s")
    print(f"  as is, {totals[args.against] / totals['as is']:.2f}x as fast as {args.against}; "
          f"transfer predictions identical: {same}")


if __name__ == "__main__":
    main()
