"""Benchmark: our jitted train steps against the PyTorch twin's (bench/torch_twin.py) on the same weights, one process.

    nice -n 19 python bench/bench_twin.py [--repeats 5] [--quick] [--compile] [--json PATH]
    nice -n 19 python bench/bench_twin.py --blocks   # each block kind alone, forward + backward
    BENCH_THREADS=1 taskset -c 0 python bench/bench_twin.py --quick   # both frameworks on one core

Both train steps (forward, backward, global-norm clipping, Adam) of each branch,
JAX and torch timed in turn, alternating which runs first, so that the load of
a shared machine falls on both alike; the medians give samples/s and the ratio
jax/torch, with each side's fastest step, the interquartile range of its steps and
the cores it kept busy over the timed steps (each thread's CPU time from
/proc/self/task, compile and warm-up left out). Sizes: the paper's (batch 20, 32 frames, D 64, L 2) and batch 80 /
64 frames (--quick: the paper's only). For each JAX step: its FLOPs from XLA's
cost analysis and the achieved FLOP/s as a share of this CPU's float32 peak
(lscpu: cores x clock x FMA lanes; the assumption is printed). --compile adds a
torch.compile row (forward and loss compiled). --json PATH writes
{"stylizer": {"jax": s/s, "torch": s/s}, "generator": {...}} at the paper's
sizes (float32, eager torch). Prints figures; asserts nothing about time.
"""

import argparse
import json
import os
import pathlib
import re
import statistics
import subprocess
import time

import jax
import jax.numpy as jnp
import numpy as np
import torch
import torch_twin as twin
from common import random_batch, thread_cpu_seconds

from jaxstyle.config import base_config
from jaxstyle.models import ModelConfig
from jaxstyle.training import state
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.steps import make_optimizer, make_train_step

THREADS = int(os.environ.get("BENCH_THREADS", 2))  # torch's threads; 1 with `taskset -c 0` for one core
PAPER, LARGE = (20, 32), (80, 64)


def cpu_peak() -> tuple[float, int, str]:
    """(float32 peak FLOP/s, cores, how it was reckoned) from lscpu: cores x clock x FMA units x lanes x 2."""
    text = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    field = lambda name: re.search(rf"^{name}:\s*(.+)$", text, re.M)  # noqa: E731
    cores = int(field(r"Core\(s\) per socket").group(1)) * int(field(r"Socket\(s\)").group(1))
    mhz_field = field("CPU max MHz") or field("CPU MHz")
    if mhz_field:
        mhz, source = float(mhz_field.group(1)), "lscpu"
    else:
        mhz = float(re.search(r"cpu MHz\s*:\s*([\d.]+)", pathlib.Path("/proc/cpuinfo").read_text()).group(1))
        source = "/proc/cpuinfo (lscpu gives none)"
    flags = field("Flags").group(1).split()
    lanes = 16 if "avx512f" in flags else 8 if "avx2" in flags else 4
    peak = cores * mhz * 1e6 * 2 * lanes * 2
    how = (f"{cores} cores x {mhz:.0f} MHz ({source}) x 2 FMA units x {lanes} fp32 lanes "
           f"({'AVX-512' if lanes == 16 else 'AVX2' if lanes == 8 else 'SSE'}) x 2 flops = {peak / 1e9:.1f} GFLOP/s "
           "(assumed: 2 FMA units per core, no turbo)")
    return peak, cores, how


def jax_side(branch: str, model_cfg, loss_cfg, train_cfg, data: dict):
    """(run(i) -> seconds, XLA cost analysis, compile s) of our jitted step; params created from seed 0."""
    graphdef, params = state.create(branch, model_cfg, 0)
    tx = make_optimizer(train_cfg.learning_rate, train_cfg.grad_clip)
    step = make_train_step(branch, graphdef, tx, loss_cfg)
    opt_state, key = tx.init(params), jax.random.key(0)
    data = jax.device_put(data)
    t0 = time.perf_counter()
    compiled = step.lower(params, opt_state, data, key).compile()
    compile_s = time.perf_counter() - t0
    cost = _cost(compiled)
    carry = {"params": params, "opt_state": opt_state}

    def run(i: int) -> float:
        t, c = time.perf_counter(), time.process_time()
        carry["params"], carry["opt_state"], terms = compiled(carry["params"], carry["opt_state"], data,
                                                              jax.random.fold_in(key, i + 1))  # warm-ups pass i = -1
        jax.block_until_ready(terms)
        run.cpu.append(time.process_time() - c)  # CPU seconds of all the process's threads
        return time.perf_counter() - t

    run.cpu = []
    return run, cost, compile_s


def torch_side(branch: str, model_cfg, loss_cfg, train_cfg, data: dict, compile_loss: bool):
    """(run(i) -> seconds, first-step s) of the twin's step on the same initial weights."""
    _, params = state.create(branch, model_cfg, 0)
    net = twin.twin_of(branch, model_cfg, params)
    step, _ = twin.make_train_step(branch, net, loss_cfg, train_cfg.learning_rate, train_cfg.grad_clip,
                                   compile_loss=compile_loss)
    batch = twin.to_torch(data)

    def run(i: int) -> float:
        t = time.perf_counter()
        step(batch)  # the terms are computed tensors: torch on CPU runs eagerly, nothing is pending
        return time.perf_counter() - t

    t0 = time.perf_counter()
    run(-1)
    return run, time.perf_counter() - t0


class CoreUse:
    """A run(i) function that also adds up each thread's CPU seconds over its calls (``common.thread_cpu_seconds``),
    so that the cores it keeps busy are read over the timed steps alone, compile and warm-up left out."""

    def __init__(self, run):
        self.run, self.wall, self.cpu = run, 0.0, {}

    def __call__(self, i: int) -> float:
        before = thread_cpu_seconds()
        seconds = self.run(i)
        after = thread_cpu_seconds()
        self.wall += seconds
        for tid, total in after.items():
            self.cpu[tid] = self.cpu.get(tid, 0.0) + total - before.get(tid, 0.0)
        return seconds

    def cores_busy(self) -> tuple[float, list[float]]:
        """(CPU seconds / wall seconds of all threads, of each busy thread from the busiest)."""
        busy = sorted((c / self.wall for c in self.cpu.values() if c > 0), reverse=True)
        return sum(busy), busy


BLOCKS = ("SA", "TA", "SAIN", "TAIN", "TADA", "SADA")


def block_pair(name: str, cfg):
    """(jax fn(params, x, mask, style) -> loss, params, twin block) of one block kind, same weights."""
    from flax import nnx

    import jaxstyle.nn as jnn
    args = (cfg.dim, cfg.heads, cfg.mlp_ratio) + ((cfg.frames,) if name.startswith("T") else ())
    graphdef, params = nnx.split(getattr(jnn, name)(*args, rngs=nnx.Rngs(0)), nnx.Param)
    styled = name.endswith("DA")

    def loss(p, x, mask, style):
        block = nnx.merge(graphdef, p, copy=True)
        y = block(x, style, mask) if styled else block(x, mask)
        return jnp.mean(jnp.square(y))

    return loss, params, twin.load_flax_params(getattr(twin, name)(*args), params), styled


def measure_blocks(batch: int, frames: int, repeats: int) -> None:
    """Forward + backward seconds of each block kind alone, JAX against the twin (interleaved)."""
    config = base_config()
    config.data.window = frames
    cfg = ModelConfig.from_config(config)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(batch, frames, cfg.joints, cfg.dim)).astype(np.float32)
    style = rng.normal(size=(batch, cfg.joints, cfg.dim)).astype(np.float32)
    mask = np.ones((batch, frames), bool)
    tx_, tmask, tstyle = (torch.from_numpy(a) for a in (x, mask, style))
    for name in BLOCKS:
        loss, params, block, styled = block_pair(name, cfg)
        grad = jax.jit(jax.value_and_grad(loss, argnums=(0, 1))).lower(params, x, mask, style).compile()
        flops = float(_cost(grad).get("flops", float("nan")))

        def run_jax(i, grad=grad, params=params):
            t = time.perf_counter()
            jax.block_until_ready(grad(params, x, mask, style))
            return time.perf_counter() - t

        def run_torch(i, block=block, styled=styled):
            t = time.perf_counter()
            xi = tx_.clone().requires_grad_(True)
            y = block(xi, tstyle, tmask) if styled else block(xi, tmask)
            y.square().mean().backward()
            return time.perf_counter() - t

        run_jax(-1), run_torch(-1)
        median = interleaved({"jax": run_jax, "torch": run_torch}, repeats)
        print(f"block {name:5s} fwd+bwd  jax {1e3 * median['jax']:7.1f} ms  torch {1e3 * median['torch']:7.1f} ms  "
              f"jax/torch speed {median['torch'] / median['jax']:5.2f}  {flops / 1e9:6.2f} GFLOP "
              f"({flops / median['jax'] / 1e9:5.1f} GFLOP/s in jax)", flush=True)


def _cost(compiled) -> dict:
    cost = compiled.cost_analysis()
    return cost[0] if isinstance(cost, (list, tuple)) else cost


def interleaved(runs: dict, repeats: int, spread: dict | None = None) -> dict:
    """Median seconds of each run, the runs taking turns (the order rotating every repeat); `spread`, when given,
    receives each run's (fastest, interquartile range) in seconds."""
    names, times = list(runs), {name: [] for name in runs}
    for r in range(repeats):
        for k in range(len(names)):
            name = names[(r + k) % len(names)]
            times[name].append(runs[name](r))
    if spread is not None:
        for name, t in times.items():
            q = statistics.quantiles(t, n=4) if len(t) >= 2 else [t[0], t[0], t[0]]
            spread[name] = (min(t), q[2] - q[0])
    return {name: statistics.median(t) for name, t in times.items()}


def measure(branch: str, batch: int, frames: int, args, peak: float, cores: int) -> dict:
    """samples/s of every row of one branch and size; prints them."""
    config = base_config()
    config.data.window = frames
    model_cfg, loss_cfg = ModelConfig.from_config(config), LossConfig.from_config(config)
    data = random_batch(batch, frames, np.random.default_rng(0))
    rows = [("float32", False)] + ([("float32, torch.compile", True)] if args.compile else [])
    run_jax, cost, compile_s = jax_side(branch, model_cfg, loss_cfg, config.train, data)  # the same JAX step for every row
    flops, moved = float(cost.get("flops", float("nan"))), float(cost.get("bytes accessed", float("nan")))
    out = {}
    for label, compile_loss in rows:
        try:
            run_torch, first_s = torch_side(branch, model_cfg, loss_cfg, config.train, data, compile_loss)
        except Exception as error:  # noqa: BLE001 -- a torch.compile failure is reported, not fatal
            print(f"{branch:9s} {batch:5d} {frames:6d}  {label:24s} torch failed: {type(error).__name__}: "
                  f"{str(error).splitlines()[0][:200]}", flush=True)
            continue
        run_jax(-1)  # warm-up
        use = {"jax": CoreUse(run_jax), "torch": CoreUse(run_torch)}
        spread = {}
        median = interleaved(use, args.repeats, spread)
        rate = {side: batch / s for side, s in median.items()}
        share = flops / median["jax"] / peak
        # Per CPU second the step got (load-independent, unlike the wall clock): share of one core's peak.
        cpu_share = flops / statistics.median(run_jax.cpu[-args.repeats:]) / (peak / cores)
        print(f"{branch:9s} {batch:5d} {frames:6d}  {label:24s} {rate['jax']:9.1f} {rate['torch']:9.1f} "
              f"{rate['jax'] / rate['torch']:7.2f}  {flops / 1e9:8.2f} {flops / median['jax'] / 1e9:8.1f} "
              f"{100 * share:6.1f}%  {flops / moved:5.1f} FLOP/B  {100 * cpu_share:.1f}% per CPU-s  compile {compile_s:.1f} s / torch first step "
              f"{first_s:.1f} s", flush=True)
        for side in ("jax", "torch"):
            fastest, iqr = spread[side]
            total, threads = use[side].cores_busy()
            print(f"{'':9s} {'':5s} {'':6s}  {side + ':':24s} fastest {batch / fastest:.1f} samples/s, IQR "
                  f"{1e3 * iqr:.0f} ms of {1e3 * median[side]:.0f} ms; {total:.2f} cores busy over the timed steps "
                  f"(per thread: {', '.join(f'{b:.2f}' for b in threads[:6])})", flush=True)
        out[label] = rate
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="the paper's sizes only")
    parser.add_argument("--sizes", help="BATCHxFRAMES,... instead (e.g. 80x64)")
    parser.add_argument("--compile", action="store_true", help="add a torch.compile row")
    parser.add_argument("--branches", default="stylizer,generator")
    parser.add_argument("--blocks", action="store_true",
                        help="instead: forward + backward of each block kind alone, at the paper's sizes")
    parser.add_argument("--json", type=pathlib.Path, help="write the paper-size float32 samples/s here")
    parser.add_argument("--peak", type=float, help="the peak to read the FLOP/s against, GFLOP/s: the best "
                                                   "2-thread rate of bench/bench_peak.py (default: lscpu's nominal)")
    args = parser.parse_args()
    torch.set_num_threads(THREADS)
    peak, cores, how = cpu_peak()
    if args.peak:  # measured on the CPUs this process may run on (one under `taskset -c 0`)
        peak, cores = args.peak * 1e9, len(os.sched_getaffinity(0))
        how = f"{args.peak:.1f} GFLOP/s on {cores} core(s), the matrix-product rate bench/bench_peak.py measured"
    print(f"jax {jax.__version__} on {jax.devices()[0].device_kind} x {jax.device_count()}; "
          f"torch {torch.__version__}, {torch.get_num_threads()} threads")
    print(f"float32 peak: {how}")
    print(f"{'branch':9s} {'batch':>5s} {'frames':>6s}  {'row':24s} {'jax s/s':>9s} {'torch s/s':>9s} "
          f"{'jax/tor':>7s}  {'GFLOP':>8s} {'GFLOP/s':>8s} {'%peak':>7s}  (FLOPs per byte XLA moves)")
    if args.blocks:
        measure_blocks(*PAPER, args.repeats)
        return
    sizes = [PAPER] + ([] if args.quick else [LARGE])
    if args.sizes:
        sizes = [tuple(int(v) for v in size.split("x")) for size in args.sizes.split(",")]
    result = {}
    for branch in args.branches.split(","):
        for batch, frames in sizes:
            rows = measure(branch, batch, frames, args, peak, cores)
            if (batch, frames) == PAPER and "float32" in rows:
                result[branch] = rows["float32"]
    if args.json:
        args.json.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
