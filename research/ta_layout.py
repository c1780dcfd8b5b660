"""Probe: a TA block in today's layout against the same block kept in [B, J, T, D] (issue: the layout change).

Today a TA block works on [B, T, J, D] and swaps the time and joint axes around its attention only (two
transposes). Kept in [B, J, T, D], the block transposes at its entry and exit instead (two transposes), because
the SA block before it and after it attend over the joints. This probe times both, forward and backward, jitted,
side by side in one process (alternating, so a busy host slows both alike), and checks they agree.

    python research/ta_layout.py [--repeats 60]
"""

import argparse
import time

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

from jaxstyle.nn import TA
from jaxstyle.nn.layers import maybe


def ta_in_jtd(block: TA, x, mask):
    """The TA block's arithmetic with [B, J, T, D] kept through it: transposed on entry and on exit."""
    h = jnp.swapaxes(x, 1, 2)                       # [B, J, T, D]
    h = h + block.pos.table[...][: h.shape[2]][None, None]
    h = h + block.attn(maybe(block.norm1, h), mask[:, None, :])
    h = h + block.mlp(maybe(block.norm2, h))
    return jnp.swapaxes(h, 1, 2)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=60)
    parser.add_argument("--batch", type=int, default=20)
    args = parser.parse_args()
    b, t, j, d = args.batch, 32, 21, 64                # configs/xia.py: batch 20, 32 frames, 21 joints, D 64
    block = TA(d, 4, 4, t, rngs=nnx.Rngs(0))
    graphdef, params = nnx.split(block)
    x = jax.random.normal(jax.random.key(1), (b, t, j, d))
    mask = jnp.arange(t)[None] < jnp.asarray(np.random.default_rng(0).integers(16, t + 1, b))[:, None]

    def loss(forward):
        def f(params, x):
            y = forward(nnx.merge(graphdef, params), x, mask)
            return jnp.sum(jnp.square(y)), y
        return jax.jit(jax.value_and_grad(f, has_aux=True))

    calls = {"today (swap around attention)": loss(lambda m, x, k: m(x, k)), "[B, J, T, D] through the block":
             loss(ta_in_jtd)}
    outs = {name: jax.block_until_ready(call(params, x)) for name, call in calls.items()}
    (a, ya), ga = outs[next(iter(calls))]
    for name, ((v, y), g) in outs.items():
        pairs = [(y, ya)] + list(zip(jax.tree.leaves(g), jax.tree.leaves(ga)))
        err = max(float(jnp.max(jnp.abs(p - q)) / jnp.max(jnp.abs(q))) for p, q in pairs)
        print(f"{name}: largest difference from today's output and gradients {err:.1e} of their largest value")
    times = {name: [] for name in calls}
    for _ in range(args.repeats):
        for name, call in calls.items():
            start = time.perf_counter()
            jax.block_until_ready(call(params, x))
            times[name].append(time.perf_counter() - start)
    base = np.median(times[next(iter(calls))])
    for name, ts in times.items():
        print(f"{name}: median {1e3 * np.median(ts):.2f} ms, fastest {1e3 * min(ts):.2f} ms, "
              f"today / this {base / np.median(ts):.2f}x")


if __name__ == "__main__":
    main()
