"""A learnable per-channel scale and shift (the affine part of a normalisation layer)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx


class ChannelAffine(nnx.Module):
    """x [..., D] * scale [D] + shift [D], starting at the identity."""

    def __init__(self, dim: int):
        self.scale = nnx.Param(jnp.ones((dim,)))
        self.shift = nnx.Param(jnp.zeros((dim,)))

    def __call__(self, x: jax.Array) -> jax.Array:
        return x * self.scale[...] + self.shift[...]
