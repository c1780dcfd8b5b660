"""Benchmark: train-step throughput and compile time of both branches at the paper's sizes.

    python bench/bench_train_step.py [--repeats 5] [--quick]

Paper sizes: batch 20, 32 frames, 21 joints, D 64, L 2 (configs/xia.py). Then
how throughput grows with the batch size (at 32 frames) and with the frames
(at batch 20). Random standardised inputs with balanced labels; the numbers
do not depend on the values. Prints figures only; it asserts nothing about time.
"""

import argparse
import pathlib
import statistics
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1]))

import jax  # noqa: E402
import numpy as np  # noqa: E402

from jaxstyle.config import base_config  # noqa: E402
from jaxstyle.models import ModelConfig  # noqa: E402
from jaxstyle.training import state  # noqa: E402
from jaxstyle.training.losses_config import LossConfig  # noqa: E402
from jaxstyle.training.steps import make_optimizer, make_train_step  # noqa: E402


def _batch(batch: int, frames: int, rng: np.random.Generator) -> dict:
    return {"motion": rng.normal(size=(batch, frames, 21, 3)).astype(np.float32),
            "mask": np.ones((batch, frames), bool),
            "style": (np.arange(batch) // 2 % 8).astype(np.int32),   # 2x2 style x action squares
            "action": (np.arange(batch) % 2 + np.arange(batch) // 4 * 2 % 6).astype(np.int32)}


def measure(branch: str, batch: int, frames: int, repeats: int) -> tuple[float, float]:
    """(compile seconds, samples per second) of one branch's jitted step."""
    config = base_config()
    config.data.window = frames
    model_cfg = ModelConfig.from_config(config)
    graphdef, params = state.create(branch, model_cfg, 0)
    tx = make_optimizer(1e-3, 1.0)
    step = make_train_step(branch, graphdef, tx, LossConfig.from_config(config))
    opt_state = tx.init(params)
    data = _batch(batch, frames, np.random.default_rng(0))
    key = jax.random.key(0)
    t0 = time.perf_counter()
    compiled = step.lower(params, opt_state, data, key).compile()
    compile_s = time.perf_counter() - t0
    params, opt_state, _ = compiled(params, opt_state, data, key)  # warm-up
    times = []
    for r in range(repeats):
        t = time.perf_counter()
        params, opt_state, terms = compiled(params, opt_state, data, jax.random.fold_in(key, r))
        jax.block_until_ready(terms)
        times.append(time.perf_counter() - t)
    return compile_s, batch / statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="paper sizes only")
    args = parser.parse_args()
    print(f"device: {jax.devices()[0].device_kind} x {jax.device_count()}")
    print(f"{'branch':10s} {'batch':>5s} {'frames':>6s} {'compile s':>9s} {'samples/s':>9s}")
    cases = [(20, 32)]
    if not args.quick:
        cases += [(b, 32) for b in (8, 40, 80)] + [(20, f) for f in (16, 64)]
    for branch in ("stylizer", "generator"):
        for batch, frames in cases:
            compile_s, rate = measure(branch, batch, frames, args.repeats)
            print(f"{branch:10s} {batch:5d} {frames:6d} {compile_s:9.1f} {rate:9.1f}", flush=True)


if __name__ == "__main__":
    main()
