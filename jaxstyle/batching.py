"""One way to call a network on many windows: one jitted call per (network, function), fixed-size batches.

``model_call`` is cached per (graphdef, fn), so every caller of the same function of the same network shares one
jitted object, compiled once per input shape; ``over_batches`` pads the last batch, so the call sees a single shape.
A call that draws random numbers per batch (the generator's latent codes, the GRU evaluator's initial state) passes
its size, because the draws follow the batches. Every batch is dispatched before any result is fetched, so the host
slices the next batch while the previous one runs.
"""

from __future__ import annotations

import functools
from typing import Any, Callable

import jax
import numpy as np
from flax import nnx

# Rows per batch when the caller does not say.
BATCH = 256


@functools.lru_cache(maxsize=64)
def model_call(graphdef: nnx.GraphDef, fn: Callable[..., Any]) -> Callable[..., Any]:
    """fn(model, *args) as a jitted call(states, *args); `fn` must be a module-level function (it is a cache key)."""

    @jax.jit
    def call(states: tuple, *args):
        return fn(nnx.merge(graphdef, *states, copy=True), *args)

    return call


def bound(graphdef: nnx.GraphDef, fn: Callable[..., Any], *states) -> Callable[..., Any]:
    """model_call(graphdef, fn) with its states given: a jitted call of the arrays alone."""
    return functools.partial(model_call(graphdef, fn), states)


def even_size(rows: int, most: int = BATCH, multiple: int = 8) -> int:
    """Rows per batch that split `rows` into the fewest batches of at most `most` with the least padding.

    Rounded up to a multiple of `multiple` (so that nearby row counts share a shape), never above `most`.
    """
    batches = max(1, -(-rows // most))
    per = -(-rows // batches)
    return min(most, -(-per // multiple) * multiple)


def bucket_size(rows: int, most: int = BATCH) -> int:
    """Rows per batch for `rows` rows: the power of two (at least 8) that holds them, up to `most`;
    beyond `most`, the fewest near-equal batches, rounded up to a multiple of 32 (at most `most`)."""
    if rows <= most:
        return min(most, max(8, 1 << (max(rows, 1) - 1).bit_length()))
    return even_size(rows, most, multiple=32)


def over_batches(call: Callable[..., Any], *arrays: np.ndarray, size: int | None = None,
                 key: jax.Array | None = None) -> Any:
    """call(*batch) over fixed-size batches of the arrays' leading axis, concatenated (NumPy arrays).

    `call` returns an array or a pytree of arrays with the batch as leading axis. With `key`, call also gets a key
    of its own per batch: fold_in(key, batch number). `size` None: ``bucket_size`` of the row count.
    """
    n = len(arrays[0])
    if n == 0:
        raise ValueError("over_batches needs at least one row")
    size = bucket_size(n) if size is None else size
    if size < 1:
        raise ValueError(f"the batch size must be positive, got {size}")
    outputs = []
    for number, start in enumerate(range(0, n, size)):
        parts = [np.asarray(a[start:start + size]) for a in arrays]
        count = len(parts[0])
        if count < size:  # pad to the one batch shape: one compilation for every call
            parts = [np.concatenate([p, np.repeat(p[-1:], size - count, axis=0)]) for p in parts]
        if key is not None:
            parts.append(jax.random.fold_in(key, number))
        outputs.append((count, call(*parts)))
    fetched = jax.device_get([out for _, out in outputs])
    cut = [jax.tree.map(lambda x, c=count: np.asarray(x)[:c], out) for (count, _), out in zip(outputs, fetched)]
    return jax.tree.map(lambda *xs: np.concatenate(xs), *cut)
