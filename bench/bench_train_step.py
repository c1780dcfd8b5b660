"""Benchmark: train-step throughput and compile time of both branches at the paper's sizes.

    python bench/bench_train_step.py [--repeats 5] [--quick]
    XLA_FLAGS=--xla_force_host_platform_device_count=2 python bench/bench_train_step.py --devices
    python bench/bench_train_step.py --threads

``--devices`` times each branch's step at the paper's sizes on one device and with
the batch split over all devices (the data-parallel step of train.py), interleaved
in one process; on a CPU, XLA_FLAGS makes the cores several devices.

``--threads`` times one step of both branches one after the other and at once from
two Python threads (each branch its own jitted program), alternating.

Paper sizes: batch 20, 32 frames, 21 joints, D 64, L 2 (configs/xia.py). Then
how throughput grows with the batch size (at 32 frames) and with the frames
(at batch 20). Random standardised inputs with balanced labels; the numbers
do not depend on the values. Prints figures only; it asserts nothing about time.
"""

import argparse
import statistics
import threading
import time

import jax
from common import train_step_and_inputs

from jaxstyle.training import sharding


def measure(branch: str, batch: int, frames: int, repeats: int) -> tuple[float, float]:
    """(compile seconds, samples per second) of one branch's jitted step."""
    step, params, opt_state, data, key = train_step_and_inputs(branch, batch, frames)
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


def _placed_step(branch: str, batch: int, frames: int, devices: list):
    """[compiled step, params, opt_state, batch, key] of one branch with the batch split over `devices`."""
    step, params, opt_state, data, key = train_step_and_inputs(branch, batch, frames)
    mesh = sharding.make_mesh(devices)
    params, opt_state = sharding.replicate((params, opt_state), mesh)
    data = sharding.shard_batch(data, mesh)
    return [step.lower(params, opt_state, data, key).compile(), params, opt_state, data, key]


def compare_devices(repeats: int) -> None:
    """Samples/s of each branch on one device and on all of them, timed interleaved."""
    batch, frames = 20, 32
    print(f"devices: {jax.device_count()} x {jax.devices()[0].device_kind}; batch {batch}, {frames} frames")
    for branch in ("stylizer", "generator"):
        runs = [_placed_step(branch, batch, frames, d) for d in (jax.devices()[:1], jax.devices())]
        times = [[], []]
        for r in range(repeats + 1):
            for i, run in enumerate(runs):
                compiled, params, opt_state, data, key = run
                t = time.perf_counter()
                run[1], run[2], terms = compiled(params, opt_state, data, jax.random.fold_in(key, r))
                jax.block_until_ready(terms)
                if r:  # the first call of each is a warm-up
                    times[i].append(time.perf_counter() - t)
        one, many = (batch / statistics.median(t) for t in times)
        print(f"{branch:10s} 1 device {one:6.1f} samples/s, {jax.device_count()} devices {many:6.1f} samples/s "
              f"({many / one:.2f}x)", flush=True)


def compare_threads(repeats: int) -> None:
    """Seconds of one step of both branches: sequential against two threads at once, alternating."""
    runs = {}
    for branch in ("stylizer", "generator"):
        step, params, opt_state, data, key = train_step_and_inputs(branch, 20, 32)
        runs[branch] = [step.lower(params, opt_state, data, key).compile(), params, opt_state, data, key]

    def call(branch, r):
        compiled, params, opt_state, data, key = runs[branch]
        runs[branch][1], runs[branch][2], terms = compiled(params, opt_state, data, jax.random.fold_in(key, r))
        jax.block_until_ready(terms)

    times = {"sequential": [], "two threads": []}
    for r in range(repeats + 1):
        t = time.perf_counter()
        for branch in runs:
            call(branch, r)
        sequential = time.perf_counter() - t
        t = time.perf_counter()
        threads = [threading.Thread(target=call, args=(branch, r)) for branch in runs]
        for thread in threads:
            thread.start()
        for thread in threads:
            thread.join()
        if r:  # the first round is a warm-up
            times["sequential"].append(sequential)
            times["two threads"].append(time.perf_counter() - t)
    seq, two = (statistics.median(times[k]) for k in ("sequential", "two threads"))
    print(f"both branches, one step (batch 20, 32 frames): sequential {seq:.3f} s, two threads {two:.3f} s "
          f"({seq / two:.2f}x)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--quick", action="store_true", help="paper sizes only")
    parser.add_argument("--devices", action="store_true", help="one device against all, at the paper's sizes")
    parser.add_argument("--threads", action="store_true", help="both branches one after the other against at once")
    args = parser.parse_args()
    if args.devices:
        return compare_devices(args.repeats)
    if args.threads:
        return compare_threads(args.repeats)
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
