"""Benchmark: FK of the 21-joint model skeleton, batch 64 x 32 frames, jitted JAX vs plain NumPy.

    python bench/bench_fk.py [--batch 64] [--frames 32] [--repeats 20]

Prints compile time and run time of the forward pass and of the gradient,
beside the independent NumPy loop FK of the tests on the same input. Prints
figures only; it asserts nothing about time.
"""

import argparse
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np
from common import REPO, load_file

from jaxstyle import kinematics, quat, skeleton

numpy_loop_fk = load_file(REPO / "tests" / "reference_fk.py").world_positions


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        jax.block_until_ready(fn())
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batch", type=int, default=64)
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    parents = skeleton.MODEL_PARENTS
    joints = len(parents)
    rng = np.random.default_rng(0)
    n = args.batch * args.frames
    euler_deg = rng.uniform(-60, 60, (n, joints, 3))
    offsets = rng.normal(size=(joints, 3))
    root_pos = rng.normal(size=(n, 3))

    channels = [(("Xposition", "Yposition", "Zposition") if j == 0 else ())
                + ("Zrotation", "Yrotation", "Xrotation") for j in range(joints)]
    values = np.concatenate([root_pos] + [euler_deg[:, j] for j in range(joints)], axis=1)
    names = [str(j) for j in range(joints)]

    rot = quat.from_euler(np.radians(euler_deg), "zyx").reshape(args.batch, args.frames, joints, 4)
    lpos = np.broadcast_to(offsets, (n, joints, 3)).copy()
    lpos[:, 0] = root_pos
    lpos = lpos.reshape(args.batch, args.frames, joints, 3)
    rot_j = jnp.asarray(rot, jnp.float32)
    lpos_j = jnp.asarray(lpos, jnp.float32)

    def compile_time(make):
        """Median over 3 fresh jit objects of trace + lower + compile (the first pays JAX's start-up)."""
        times = []
        for _ in range(3):
            fn = make()
            start = time.perf_counter()
            compiled = fn.lower(rot_j, lpos_j).compile()
            times.append(time.perf_counter() - start)
        return compiled, statistics.median(times), times[0]

    np_time = _median_time(lambda: numpy_loop_fk(names, parents, offsets, channels, values),
                           max(3, args.repeats // 4))
    np_ours = _median_time(lambda: kinematics.fk_positions(rot, lpos, parents), max(3, args.repeats // 4))
    want = numpy_loop_fk(names, parents, offsets, channels, values)
    print(f"FK, {joints} joints, batch {args.batch} x {args.frames} frames ({n} poses), "
          f"{jax.devices()[0].platform}")
    print(f"  NumPy loop FK (tests/reference_fk.py) {np_time * 1e3:8.2f} ms   "
          f"jaxstyle FK on NumPy float64 {np_ours * 1e3:8.2f} ms")
    for unroll in (False, True):
        fk = lambda r, p: kinematics.fk_positions(r, p, parents, unroll=unroll)  # noqa: E731
        forward_compiled, forward_compile, forward_first = compile_time(lambda: jax.jit(lambda r, p: fk(r, p)))
        grad_compiled, grad_compile, grad_first = compile_time(
            lambda: jax.jit(jax.grad(lambda r, p: jnp.sum(fk(r, p) ** 2))))
        fwd_time = _median_time(lambda: forward_compiled(rot_j, lpos_j), args.repeats)
        grad_time = _median_time(lambda: grad_compiled(rot_j, lpos_j), args.repeats)
        got = np.asarray(forward_compiled(rot_j, lpos_j)).reshape(n, joints, 3)
        err = np.abs(got - want).max() / np.abs(want).max()
        name = "unroll=True (one step per level)" if unroll else "unroll=False (default, lax.scan over levels)"
        print(f"  {name}")
        print(f"    compile (median of 3): forward {forward_compile:6.2f} s   gradient {grad_compile:6.2f} s"
              f"   (first: {forward_first:.2f} s, {grad_first:.2f} s)")
        print(f"    run: jit forward {fwd_time * 1e3:8.2f} ms   jit gradient {grad_time * 1e3:8.2f} ms")
        print(f"    ratio NumPy loop / jit forward = {np_time / fwd_time:6.1f}x   "
              f"max relative difference to NumPy float64: {err:.2e}")


if __name__ == "__main__":
    main()
