"""Where a train step's time goes: XLA's ops of one branch's jitted step, by kind, from a profiler trace.

    python bench/profile_step.py [--branch stylizer|generator] [--steps 5] [--top 15]

Builds the branch's step at the paper's sizes (batch 20, 32 frames, D 64, L 2;
random standardised inputs, as bench_train_step.py), runs a few warm-up steps,
then traces `--steps` steps with ``jax.profiler.trace`` and reads the trace back
(``jax.profiler.ProfileData``). Prints the wall time per step, how long each of
XLA's worker threads was busy running ops, the op time per step by kind (the
fusion's name without its number: the ``ynn_fusion`` / ``dot`` kinds are the
matrix products, ``copy``/``transpose``/``slice`` ones move data), and the
single ops that took longest, with the shape of what each computes (from the
compiled HLO). Prints figures only; it asserts nothing.
"""

import argparse
import collections
import pathlib
import re
import sys
import tempfile
import time

import jax
from common import train_step_and_inputs
from jax.profiler import ProfileData


def op_times(trace_dir: str) -> dict[tuple[str, str], float]:
    """{(thread, op name): nanoseconds} of every op event on XLA's worker threads."""
    files = list(pathlib.Path(trace_dir).rglob("*.xplane.pb"))
    if not files:
        sys.exit(f"error: the profiler wrote no trace under {trace_dir}")
    times: dict[tuple[str, str], float] = collections.defaultdict(float)
    for plane in ProfileData.from_file(str(files[0])).planes:
        for line in plane.lines:
            if "Eigen" not in line.name:  # XLA:CPU's intra-op pool, which runs the thunks
                continue
            for event in line.events:
                if not event.name.startswith(("ThunkExecutor", "end: ")):
                    times[(line.name, event.name)] += event.duration_ns
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--branch", choices=("stylizer", "generator"), default="stylizer")
    parser.add_argument("--steps", type=int, default=5)
    parser.add_argument("--top", type=int, default=15)
    args = parser.parse_args()
    step, params, opt_state, batch, key = train_step_and_inputs(args.branch, 20, 32)
    compiled = step.lower(params, opt_state, batch, key).compile()
    for i in range(3):
        params, opt_state, terms = compiled(params, opt_state, batch, jax.random.fold_in(key, i))
    jax.block_until_ready(terms)
    with tempfile.TemporaryDirectory() as tmp:
        start = time.perf_counter()
        with jax.profiler.trace(tmp):
            for i in range(args.steps):
                params, opt_state, terms = compiled(params, opt_state, batch, jax.random.fold_in(key, 10 + i))
            jax.block_until_ready(terms)
        wall = (time.perf_counter() - start) / args.steps
        times = op_times(tmp)
    per_step = {k: v / args.steps / 1e6 for k, v in times.items()}  # ms
    threads = collections.defaultdict(float)
    kinds = collections.defaultdict(float)
    ops = collections.defaultdict(float)
    for (thread, name), ms in per_step.items():
        threads[thread] += ms
        kinds[re.sub(r"\.\d+$", "", name)] += ms
        ops[name] += ms
    total = sum(kinds.values())
    print(f"{args.branch} step, paper sizes: {1e3 * wall:.0f} ms wall per step under the profiler; "
          f"op time {total:.0f} ms per step over {len(threads)} worker threads "
          f"({', '.join(f'{ms:.0f}' for ms in sorted(threads.values(), reverse=True))} ms busy)")
    print("\nop time per step by kind:")
    for kind, ms in sorted(kinds.items(), key=lambda kv: -kv[1])[:args.top]:
        print(f"  {ms:8.1f} ms  {100 * ms / total:5.1f} %  {kind}")
    hlo = compiled.as_text()
    print("\nlongest single ops:")
    for name, ms in sorted(ops.items(), key=lambda kv: -kv[1])[:args.top]:
        found = re.search(rf"%{re.escape(name)} = (\S+)", hlo)
        print(f"  {ms:8.2f} ms  {name:32s} {found.group(1) if found else ''}")


if __name__ == "__main__":
    main()
