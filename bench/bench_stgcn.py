"""Benchmark: the ST-GCN evaluator's graph convolution as static gathers (ours) against the dense contraction.

    python bench/bench_stgcn.py [--width 0.25] [--frames 32] [--repeats 10]

Builds one ST-GCN (8 classes, the evaluation's default width) and jits its forward pass on 256
windows (the evaluation's batch, inference mode) and a training gradient on 32 windows (the
evaluators' training batch, with batch norm and dropout) twice: as the module runs it
(``stgcn.graph_conv``: each joint's nonzero adjacency entries gathered) and with the graph
convolution replaced by the dense ``einsum("btvkc,kvw->btwc")`` it stands for. The two take
turns in one process. Prints the times, the ratio and the largest difference of the logits;
asserts nothing.
"""

import argparse
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np
import optax
from flax import nnx

from jaxstyle.evaluation import stgcn


def _functions(model: stgcn.STGCN, labels: jax.Array):
    """(jitted forward, jitted gradient) of `model`, traced now, under the graph_conv in place."""
    view = nnx.view(model, use_running_average=True)
    eval_def, params, rest = nnx.split(view, nnx.Param, ...)
    train_def, _, train_rest = nnx.split(model, nnx.Param, ...)

    def loss(p, x, key):
        _, logits = nnx.merge(train_def, p, train_rest, copy=True)(x, key)
        return optax.softmax_cross_entropy_with_integer_labels(logits, labels).mean()

    forward = jax.jit(lambda p, x: nnx.merge(eval_def, p, rest)(x)[1])
    gradient = jax.jit(jax.grad(loss))
    return forward, gradient, params


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--width", type=float, default=0.25)
    parser.add_argument("--frames", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=10)
    args = parser.parse_args()
    model = stgcn.STGCN(8, width=args.width, rngs=nnx.Rngs(0))
    x = jax.random.normal(jax.random.key(1), (256, args.frames, 21, 3))
    train_x, labels = x[:32], jnp.arange(32) % 8
    gathered = stgcn.graph_conv
    runs, logits = {}, {}
    for name, conv in (("gathers", gathered), ("dense", lambda h, a, table: stgcn._dense(h, a))):
        stgcn.graph_conv = conv  # read when the block is traced, just below
        try:
            forward, gradient, params = _functions(model, labels)
            logits[name] = np.asarray(forward(params, x))
            jax.block_until_ready(gradient(params, train_x, jax.random.key(0)))
        finally:
            stgcn.graph_conv = gathered
        runs[name] = (forward, gradient, params)
    times = {name: ([], []) for name in runs}
    for r in range(args.repeats):
        for name, (forward, gradient, params) in runs.items():
            t = time.perf_counter()
            jax.block_until_ready(forward(params, x))
            times[name][0].append(time.perf_counter() - t)
            t = time.perf_counter()
            jax.block_until_ready(gradient(params, train_x, jax.random.key(r)))
            times[name][1].append(time.perf_counter() - t)
    f_dense, g_dense = (statistics.median(t) for t in times["dense"])
    print(f"ST-GCN width {args.width}, {args.frames} frames; largest logit difference "
          f"{np.abs(logits['gathers'] - logits['dense']).max():.2e} (logits up to {np.abs(logits['dense']).max():.1f})")
    for name, (f, g) in times.items():
        f, g = statistics.median(f), statistics.median(g)
        print(f"  {name:8s} forward {1e3 * f:7.1f} ms / 256 windows ({f_dense / f:.2f}x), "
              f"training gradient {1e3 * g:7.1f} ms / 32 windows ({g_dense / g:.2f}x)")


if __name__ == "__main__":
    main()
