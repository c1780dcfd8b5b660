"""Instance normalisation as an explicit masked reduction."""

from __future__ import annotations

import jax
import jax.numpy as jnp

TIME, JOINTS = 1, 2  # axes of [B, T, J, D] features


def frame_weights(mask: jax.Array | None, x: jax.Array) -> jax.Array | None:
    """[B, T, 1, 1] float weights from a [B, T] mask (None stays None)."""
    if mask is None:
        return None
    return mask.astype(x.dtype)[:, :, None, None]


def moments(x: jax.Array, axis: int, mask: jax.Array | None = None) -> tuple[jax.Array, jax.Array]:
    """Mean and variance of x [B, T, J, D] over `axis`, counting only valid frames of `mask` [B, T]."""
    w = frame_weights(mask, x)
    if w is None or axis != TIME:
        mean = jnp.mean(x, axis=axis, keepdims=True)
        var = jnp.mean(jnp.square(x - mean), axis=axis, keepdims=True)
        return mean, var
    count = jnp.maximum(jnp.sum(w, axis=axis, keepdims=True), 1.0)
    mean = jnp.sum(x * w, axis=axis, keepdims=True) / count
    var = jnp.sum(jnp.square(x - mean) * w, axis=axis, keepdims=True) / count
    return mean, var


def instance_norm(x: jax.Array, axis: int, mask: jax.Array | None = None, eps: float = 1e-5) -> jax.Array:
    """x [B, T, J, D] with zero mean and unit variance per sample and channel along `axis`.

    axis=1 (time) normalises each joint's channels over the valid frames of
    `mask`; axis=2 (joints) normalises each frame's channels over the joints.
    """
    mean, var = moments(x, axis, mask)
    return (x - mean) * jax.lax.rsqrt(var + eps)
