"""Benchmark: FK of the 31-joint CMU skeleton, forward and gradient, jitted JAX against PyTorch, side by side.

    python bench/bench_fk.py [--batches 1,64,4096] [--frames 32] [--repeats 15] [--threads 1,2] [--where 4096]

Batches of windows x 32 frames x 31 joints, float32 on the CPU. JAX: ``kinematics.fk_positions`` jitted, in both
forms (``lax.scan`` over the tree depths, the default, and ``unroll=True``), timed to ``block_until_ready``.
PyTorch (``bench/torch_fk.py``, the ``bench`` extra): the per-joint loop over rotation matrices that the style-
transfer peers write, and a batched FK by tree depth (the algorithm of ours). The gradient is that of
sum(positions * a fixed random cotangent) with respect to the rotations, forward pass included. PyTorch runs with
each of ``--threads`` intra-op thread counts (on shared cores one thread can beat two: its OpenMP threads wait on
each other while other jobs hold a core). Each repeat runs every implementation once in turn; the table gives min
and median milliseconds and each JAX form's speed-up over the fastest PyTorch row (by median). "GB/s" is the input and output arrays' bytes over the median time (the least any FK must
move), beside what a plain copy of the same bytes reaches. ``--where B`` also traces the JAX forms at batch B with
``jax.profiler`` and prints their op time by kind (as bench/profile_step.py, but over all of XLA's threads: FK's
small ops also run on the client thread that calls them): where the time goes. Prints figures only;
it asserts only that all forms agree.
"""

import argparse
import collections
import pathlib
import re
import statistics
import tempfile
import time

import jax
import jax.numpy as jnp
import numpy as np

from jaxstyle import kinematics, skeleton

PARENTS = skeleton.SOURCE_PARENTS


def inputs(batch: int, frames: int, seed: int = 0):
    """Random unit quaternions [B, T, 31, 4], translations [B, T, 31, 3] and a cotangent [B, T, 31, 3] (float32)."""
    rng = np.random.default_rng(seed)
    joints = len(PARENTS)
    rot = rng.normal(size=(batch, frames, joints, 4)).astype(np.float32)
    rot /= np.linalg.norm(rot, axis=-1, keepdims=True)
    local = np.broadcast_to(rng.normal(size=(joints, 3)), (batch, frames, joints, 3)).astype(np.float32).copy()
    local[..., 0, :] = rng.normal(size=(batch, frames, 3))
    return rot, local, rng.normal(size=(batch, frames, joints, 3)).astype(np.float32)


def jax_forms(rot, local, cotangent):
    """{name: (forward(), gradient(), compile seconds (forward, gradient))}."""
    r, p, c = (jax.device_put(jnp.asarray(x)) for x in (rot, local, cotangent))
    forms = {}
    for unroll in (False, True):
        def positions(rr, pp, unroll=unroll):
            return kinematics.fk_positions(rr, pp, PARENTS, unroll=unroll)

        compiled, seconds = [], []
        for fn, args in ((jax.jit(positions), (r, p)),
                         (jax.jit(jax.grad(lambda rr, pp, cc: jnp.sum(positions(rr, pp) * cc))), (r, p, c))):
            start = time.perf_counter()
            compiled.append(fn.lower(*args).compile())
            seconds.append(time.perf_counter() - start)
        forward, gradient = compiled
        forms["jax unroll" if unroll else "jax scan"] = (
            lambda f=forward: jax.block_until_ready(f(r, p)),
            lambda g=gradient: jax.block_until_ready(g(r, p, c)), seconds)
    return forms


def torch_forms(rot, local, cotangent, threads):
    """{name: (forward(), gradient())} of the PyTorch FKs at each thread count, or {} without torch."""
    try:
        import torch
        import torch_fk
    except ImportError:
        print("torch is not installed (pip install -e '.[bench]'): JAX only")
        return {}
    r, p, c = (torch.from_numpy(x) for x in (rot, local, cotangent))
    by_depth = torch_fk.make_fk_by_depth(PARENTS)
    forms = {}
    for n in threads:
        for name, fk in (("joint loop", lambda rr, pp: torch_fk.fk_joint_loop(rr, pp, PARENTS)),
                         ("by depth", by_depth)):
            def forward(fk=fk, n=n):
                torch.set_num_threads(n)
                with torch.no_grad():
                    return fk(r, p)

            def gradient(fk=fk, n=n):
                torch.set_num_threads(n)
                rr = r.detach().requires_grad_(True)
                (fk(rr, p) * c).sum().backward()
                return rr.grad

            forms[f"torch {name} {n}t"] = (forward, gradient)
    return forms


def check_agreement(rot, local, forms):
    """Every form's forward pass equals the NumPy float64 FK of the same inputs (on the first window's frames)."""
    want = kinematics.fk_positions(rot[0].astype(np.float64), local[0].astype(np.float64), PARENTS)
    scale = np.abs(want).max()
    for name, form in forms.items():
        got = np.asarray(form[0]())[0]
        error = np.abs(got - want).max() / scale
        if not error < 1e-5:
            raise AssertionError(f"{name}: off the NumPy FK by {error:.2e} of the largest coordinate")


def copy_gbs(nbytes: int, repeats: int) -> float:
    """GB/s of a plain NumPy copy of `nbytes` (the memory a streaming FK must at least read and write)."""
    src = np.ones(max(nbytes // 8, 1))
    dst = np.empty_like(src)
    best = min(_timed(lambda: np.copyto(dst, src)) for _ in range(repeats))
    return 2 * src.nbytes / best / 1e9  # read and write


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def measure(batch, frames, repeats, threads):
    rot, local, cotangent = inputs(batch, frames)
    forms = {**torch_forms(rot, local, cotangent, threads), **jax_forms(rot, local, cotangent)}
    check_agreement(rot, local, forms)
    times = {(name, kind): [] for name in forms for kind in (0, 1)}
    for name, form in forms.items():  # warm-up: first calls allocate
        form[0](), form[1]()
    for _ in range(repeats):
        for name, form in forms.items():
            for kind in (0, 1):
                times[name, kind].append(_timed(form[kind]))
    nbytes = (rot.nbytes + 2 * local.nbytes, rot.nbytes + 2 * local.nbytes + cotangent.nbytes)
    return forms, times, nbytes


def report(batch, frames, forms, times, nbytes, copy_rate):
    medians = {key: statistics.median(t) for key, t in times.items()}
    print(f"\nbatch {batch} x {frames} frames x {len(PARENTS)} joints ({batch * frames} poses); "
          f"copy {copy_rate:.1f} GB/s")
    print(f"  {'form':19s} {'pass':8s} {'min ms':>9s} {'median ms':>9s} {'GB/s':>6s} {'vs fastest torch':>16s}"
          f" {'compile s':>9s}")
    for kind, label in ((0, "forward"), (1, "gradient")):
        torch_best = min((m for (n, k), m in medians.items() if k == kind and n.startswith("torch")),
                         default=float("nan"))
        for name, form in forms.items():
            median = medians[name, kind]
            extra = ""
            if name.startswith("jax"):
                extra = f" {torch_best / median:15.2f}x {form[2][kind]:9.2f}"
            print(f"  {name:19s} {label:8s} {1e3 * min(times[name, kind]):9.2f} {1e3 * median:9.2f} "
                  f"{nbytes[kind] / median / 1e9:6.2f}{extra}")


def op_times(trace_dir: str) -> dict[str, float]:
    """{op name: milliseconds} over every XLA thread of a profiler trace (the Eigen pool and the client thread)."""
    from jax.profiler import ProfileData
    times: dict[str, float] = collections.defaultdict(float)
    for path in pathlib.Path(trace_dir).rglob("*.xplane.pb"):
        for plane in ProfileData.from_file(str(path)).planes:
            for line in plane.lines:
                if line.name.startswith("tf_XLA"):
                    for event in line.events:
                        if not event.name.startswith(("ThunkExecutor", "end: ")):
                            times[event.name] += event.duration_ns / 1e6
    return times


def where_time_goes(batch: int, frames: int, top: int = 8) -> None:
    """Op time by kind (all XLA threads, from a profiler trace) of each JAX form's forward and gradient."""
    rot, local, cotangent = inputs(batch, frames)
    for name, (forward, gradient, _) in jax_forms(rot, local, cotangent).items():
        for label, fn in (("forward", forward), ("gradient", gradient)):
            fn()
            with tempfile.TemporaryDirectory() as tmp:
                start = time.perf_counter()
                with jax.profiler.trace(tmp):
                    fn()
                wall = time.perf_counter() - start
                kinds = collections.defaultdict(float)
                for op, ms in op_times(tmp).items():
                    kinds[re.sub(r"\.\d+$", "", op)] += ms
            total = sum(kinds.values())
            print(f"\n{name} {label}, batch {batch}: {1e3 * wall:.0f} ms wall under the profiler, "
                  f"{total:.0f} ms of op time over XLA's threads; by kind:")
            for kind, ms in sorted(kinds.items(), key=lambda kv: -kv[1])[:top]:
                print(f"  {ms:8.1f} ms {100 * ms / total:5.1f} %  {kind}")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--batches", default="1,64,4096")
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--threads", default="1,2", help="torch's intra-op thread counts (default: 1 and 2)")
    parser.add_argument("--where", type=int, default=None, metavar="B",
                        help="also trace the JAX forms at batch B: their op time by kind")
    parser.add_argument("--no-table", action="store_true", help="only --where's traces")
    args = parser.parse_args()
    print(f"jax {jax.__version__} on {jax.devices()[0].device_kind}; FK of the CMU skeleton, float32")
    for batch in ([] if args.no_table else (int(b) for b in args.batches.split(","))):
        repeats = max(3, args.repeats if batch < 1024 else args.repeats // 3)
        forms, times, nbytes = measure(batch, args.frames, repeats, [int(n) for n in args.threads.split(",")])
        report(batch, args.frames, forms, times, nbytes, copy_gbs(nbytes[0], 5))
    if args.where:
        where_time_goes(args.where, args.frames)


if __name__ == "__main__":
    main()
