"""Benchmark: train.py's loop against its own jitted steps (the loop's overhead), on a real config.

    python bench/bench_loop.py --data_dir ../shared/data/xia [--config configs/xia.py] [--steps 40]
    python bench/bench_loop.py --data_dir ../shared/data/xia --stylizer_only
    python bench/bench_loop.py --config configs/quickstart.py --steps 100

Runs ``jaxstyle.training.train`` for `--steps` steps in a scratch workdir, logging
every `--log_every` steps; the steps/s it logs between logs (the first interval,
which holds the compile, left out) is what train.py prints. Then, in the same
process and with the same compiled chunk, times the chunk alone on batches
assembled once before the clock starts: the jitted steps' own rate. The
difference is the loop's: batch assembly and placement, the fetch of the loss
terms at each log, the log itself. Evaluation and the checkpoint come only at
the last step, after the last log, so they are in neither figure. Prints
figures only; it asserts nothing about time.
"""

import argparse
import pathlib
import statistics
import tempfile
import time

import jax
import numpy as np

from jaxstyle.config import from_file
from jaxstyle.training import loop
from jaxstyle.training.metrics import MetricsWriter


def _config(path: str, data_dir: str, steps: int, log_every: int, stylizer_only: bool):
    config = from_file(path)
    if data_dir:
        config.data_dir = data_dir
    config.train.num_steps = steps
    config.train.log_every = log_every
    config.train.eval_every = steps
    config.train.checkpoint_every = steps
    if stylizer_only:
        config.train.generator = False
    return config


def _logged_rates(workdir: pathlib.Path) -> list[float]:
    return [r["steps_per_sec"] for r in MetricsWriter(workdir).read() if "steps_per_sec" in r]


def _jitted_rate(config, workdir: pathlib.Path, chunks: int) -> tuple[float, int]:
    """(steps/s, steps per chunk) of the session's chunk alone, on batches assembled once."""
    session = loop._setup(config, workdir)
    try:
        with jax.set_mesh(session.mesh):
            k = loop.chunk_length(config.train, 0, "stylizer" in session.branches)
            steps = np.arange(k, dtype=np.int32)
            batches = loop._chunk_batches(session, steps)
            state, metrics = session.chunk(session.train_state, batches, steps)  # warm (compiled already)
            jax.block_until_ready(metrics)
            times = []
            for _ in range(chunks):
                t = time.perf_counter()
                state, metrics = session.chunk(state, batches, steps)
                jax.block_until_ready(metrics)
                times.append(time.perf_counter() - t)
    finally:
        session.ckpt.close()
    return k / statistics.median(times), k


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--config", default="configs/xia.py")
    parser.add_argument("--data_dir", default=None, help="the config's own when not given")
    parser.add_argument("--steps", type=int, default=40)
    parser.add_argument("--log_every", type=int, default=10)
    parser.add_argument("--chunks", type=int, default=4, help="chunks timed alone (median)")
    parser.add_argument("--stylizer_only", action="store_true")
    args = parser.parse_args()
    if args.steps < 3 * args.log_every or args.steps % args.log_every:
        parser.error("--steps must be a multiple of --log_every and at least three logs long")
    config = _config(args.config, args.data_dir, args.steps, args.log_every, args.stylizer_only)
    with tempfile.TemporaryDirectory() as scratch:
        scratch = pathlib.Path(scratch)
        t = time.perf_counter()
        loop.train(config, scratch / "loop")
        wall = time.perf_counter() - t
        rates = _logged_rates(scratch / "loop")[1:]  # the first interval holds the compile
        jitted, k = _jitted_rate(config, scratch / "jitted", chunks=args.chunks)
    loop_rate = statistics.median(rates)
    print(f"{args.config} ({'stylizer only' if args.stylizer_only else 'both branches'}), "
          f"{args.steps} steps, chunks of {k}: train() {wall:.1f} s wall")
    print(f"  train.py's logged rate (intervals 2..):  {loop_rate:.3f} steps/s  {['%.3f' % r for r in rates]}")
    print(f"  the jitted chunk alone:                  {jitted:.3f} steps/s")
    print(f"  the loop runs at {loop_rate / jitted:.1%} of its jitted steps' rate")


if __name__ == "__main__":
    main()
