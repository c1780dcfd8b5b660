"""Joint embedding (linear map of each joint's xyz plus a learnable spatial embedding) and the temporal embedding."""

from __future__ import annotations

import jax
from flax import nnx


class JointEmbedding(nnx.Module):
    """Positions [B, T, J, 3] -> features [B, T, J, D]: a linear map plus a learnable per-joint embedding."""

    def __init__(self, joints: int, dim: int, *, rngs: nnx.Rngs):
        self.linear = nnx.Linear(3, dim, rngs=rngs)
        self.spatial = nnx.Param(0.02 * jax.random.normal(rngs.params(), (joints, dim)))

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.linear(x) + self.spatial[...]


class TemporalEmbedding(nnx.Module):
    """Adds a learnable per-frame embedding [T_max, D] to features [B, T, J, D] (T <= T_max)."""

    def __init__(self, frames: int, dim: int, *, rngs: nnx.Rngs):
        self.frames = frames
        self.table = nnx.Param(0.02 * jax.random.normal(rngs.params(), (frames, dim)))

    def __call__(self, x: jax.Array) -> jax.Array:
        t = x.shape[1]
        if t > self.frames:
            raise ValueError(f"a clip of {t} frames is longer than the model's window of {self.frames}")
        return x + self.table[...][:t][None, :, None, :]
