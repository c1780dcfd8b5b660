"""Probe: the train step compiled with XLA's fusion emitters (the default) against its older ones.

Both forms of each branch's step are compiled in one process (the option goes to each program as
``compiler_options``, not through XLA_FLAGS), checked to give the same loss terms, and timed interleaved, so a
busy host slows both alike. Paper sizes: batch 20, 32 frames (configs/xia.py).

    python research/fusion_emitters.py [--repeats 8]
"""

import argparse
import pathlib
import statistics
import sys
import time

import jax
import jax.numpy as jnp

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "bench"))
from common import train_step_and_inputs  # noqa: E402  (bench/common.py)

FORMS = {"fusion emitters (default)": {}, "older emitters": {"xla_cpu_use_fusion_emitters": False}}


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=8)
    args = parser.parse_args()
    for branch in ("stylizer", "generator"):
        step, params, opt_state, data, key = train_step_and_inputs(branch, 20, 32)
        runs = {}
        for name, options in FORMS.items():
            start = time.perf_counter()
            compiled = step.lower(params, opt_state, data, key).compile(compiler_options=options)
            state = jax.tree.map(jnp.copy, (params, opt_state))  # each form its own buffers: the step donates them
            runs[name] = {"call": compiled, "compile": time.perf_counter() - start, "state": state, "times": []}
        for name, run in runs.items():
            _, _, terms = run["call"](*jax.tree.map(jnp.copy, (params, opt_state)), data, key)
            print(f"{branch} {name}: first step's terms {', '.join(f'{k} {float(v):.6g}' for k, v in terms.items())}")
        for r in range(args.repeats):
            for run in runs.values():
                start = time.perf_counter()
                *state, terms = run["call"](*run["state"], data, jax.random.fold_in(key, r))
                jax.block_until_ready(terms)
                run["state"] = tuple(state)
                run["times"].append(time.perf_counter() - start)
        for name, run in runs.items():
            print(f"{branch} {name}: compile {run['compile']:.1f} s, median step "
                  f"{1e3 * statistics.median(run['times']):.0f} ms")


if __name__ == "__main__":
    main()
