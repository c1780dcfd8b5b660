"""Benchmark: reading the 48 Xia BVH files (seconds, MB/s), beside the bvhio package when installed.

    python bench/bench_bvh.py [--data ../shared/data/xia] [--repeats 5]

Prints figures only; it asserts nothing about time. bvhio is not a dependency:
`pip install bvhio` to get the comparison.
"""

import argparse
import pathlib
import statistics
import sys
import time

from common import DATA

from jaxstyle import bvh


def _time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=str(DATA / "xia"))
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    files = sorted(pathlib.Path(args.data).glob("*.bvh"))
    if not files:
        sys.exit(f"no .bvh files in {args.data}; pass --data DIR")
    megabytes = sum(f.stat().st_size for f in files) / 1e6
    print(f"{len(files)} files, {megabytes:.2f} MB, {args.repeats} repeats (median, best)")

    def ours():
        for f in files:
            bvh.read(f)

    def ours_positions():
        for f in files:
            bvh.world_positions(bvh.read(f))

    med, best = _time(ours, args.repeats)
    print(f"jaxstyle.bvh.read              {med:7.3f} s  {best:7.3f} s  {megabytes / med:7.1f} MB/s")
    med_p, _ = _time(ours_positions, args.repeats)
    print(f"jaxstyle read + world_positions {med_p:7.3f} s")
    try:
        import bvhio
    except ImportError:
        print("bvhio is not installed (pip install bvhio) - no comparison")
        return
    bvhio_reps = max(1, min(2, args.repeats))
    med_b, _ = _time(lambda: [bvhio.readAsBvh(str(f)) for f in files], bvhio_reps)
    print(f"bvhio.readAsBvh                {med_b:7.3f} s  ratio {med_b / med:6.1f}x slower than jaxstyle.bvh.read")
    med_h, _ = _time(lambda: [bvhio.readAsHierarchy(str(f)) for f in files], 1)
    print(f"bvhio.readAsHierarchy          {med_h:7.3f} s  ratio {med_h / med_p:6.1f}x slower than "
          "jaxstyle read + world_positions")


if __name__ == "__main__":
    main()
