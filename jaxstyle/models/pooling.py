"""Masked pooling of features [B, T, J, D] over valid frames (and joints)."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def pool_time(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Mean over the valid frames: [B, T, J, D] -> [B, J, D]."""
    if mask is None:
        return jnp.mean(x, axis=1)
    w = mask.astype(x.dtype)[:, :, None, None]
    return jnp.sum(x * w, axis=1) / jnp.maximum(jnp.sum(w, axis=1), 1.0)


def pool(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Mean over valid frames and all joints: [B, T, J, D] -> [B, D]."""
    return jnp.mean(pool_time(x, mask), axis=1)
