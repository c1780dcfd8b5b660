"""Benchmark: the float32 matrix-product rate this CPU reaches, at 1 and 2 threads, at the train step's sizes.

    python bench/bench_peak.py [--repeats 20] [--json PATH]

The achievable peak that the train steps' FLOP/s are read against (bench_twin.py prints those): numpy's
OpenBLAS sgemm and torch.mm, each at 1 and 2 threads, on the products of the stylizer step at the paper's sizes
(batch 20 x 32 frames x 21 joints = 13440 rows: the attention's q/k/v [13440, 64] x [64, 192], its output and
the MLP's [13440, 64] x [64, 128] and [13440, 128] x [128, 64]) and on one large square product (the best case).
From the 1-thread rate of the large product it prints the clock that rate needs at 2 AVX2 FMA units
(8 lanes, 2 FLOP each), a lower bound on the sustained clock; from the 2-thread / 1-thread ratio, whether the two
CPUs behave as two cores (about 2x) or two threads of one (about 1x). Prints figures; asserts nothing about time.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

SHAPES = [(13440, 64, 192), (13440, 64, 128), (13440, 128, 64), (2048, 2048, 2048)]  # (M, K, N)
FLOPS_PER_CYCLE = 2 * 8 * 2  # 2 FMA units x 8 float32 AVX2 lanes x 2 FLOP per FMA


def _rates(matmul, make, repeats: int) -> list[float]:
    """Median GFLOP/s of each of SHAPES."""
    out = []
    for m, k, n in SHAPES:
        a, b = make(m, k), make(k, n)
        matmul(a, b)  # warm-up (thread pool start, page faults)
        reps = max(3, repeats if m * k * n < 1e9 else repeats // 4)
        times = []
        for _ in range(reps):
            t = time.perf_counter()
            matmul(a, b)
            times.append(time.perf_counter() - t)
        out.append(2 * m * k * n / statistics.median(times) / 1e9)
    return out


def numpy_rates(threads: int, repeats: int) -> list[float]:
    """OpenBLAS reads its thread count when it loads: measured in a child process with it set."""
    env = {**os.environ, "OPENBLAS_NUM_THREADS": str(threads), "OMP_NUM_THREADS": str(threads)}
    proc = subprocess.run([sys.executable, __file__, "--numpy-child", "--repeats", str(repeats)], env=env,
                          capture_output=True, text=True, check=True)
    return json.loads(proc.stdout)


def _numpy_child(repeats: int) -> None:
    import numpy as np
    rng = np.random.default_rng(0)
    print(json.dumps(_rates(np.matmul, lambda r, c: rng.standard_normal((r, c), np.float32), repeats)))


def torch_rates(threads: int, repeats: int) -> list[float]:
    import torch
    torch.set_num_threads(threads)
    gen = torch.Generator().manual_seed(0)
    return _rates(torch.mm, lambda r, c: torch.randn(r, c, generator=gen), repeats)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--json", help="write {backend: {threads: [GFLOP/s per shape]}} here")
    parser.add_argument("--numpy-child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.numpy_child:
        _numpy_child(args.repeats)
        return
    results = {"numpy": {}, "torch": {}}
    for threads in (1, 2):
        results["numpy"][threads] = numpy_rates(threads, args.repeats)
        try:
            results["torch"][threads] = torch_rates(threads, args.repeats)
        except ImportError:
            results.pop("torch", None)
    names = ["x".join(map(str, s)) for s in SHAPES]
    print(f"{'backend':8s} {'threads':>7s}  " + "  ".join(f"{n:>16s}" for n in names) + "   GFLOP/s")
    for backend, by_threads in results.items():
        for threads, rates in by_threads.items():
            print(f"{backend:8s} {threads:7d}  " + "  ".join(f"{r:16.1f}" for r in rates))
    for backend, by_threads in results.items():
        one, two = by_threads[1][-1], by_threads[2][-1]
        print(f"{backend}: the large product at 1 thread needs a clock of at least {one / FLOPS_PER_CYCLE:.2f} GHz "
              f"(2 AVX2 FMA units); 2 threads / 1 thread = {two / one:.2f}x; best of all products at 2 threads "
              f"{max(by_threads[2]):.1f} GFLOP/s")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"shapes": SHAPES, **results}, f, indent=1)


if __name__ == "__main__":
    main()
