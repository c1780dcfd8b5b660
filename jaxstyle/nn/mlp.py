"""The position-wise MLP of every block: linear, GELU, linear."""

from __future__ import annotations

import jax
from flax import nnx


class MLP(nnx.Module):
    """x [..., D] -> [..., D] through a hidden layer of `ratio` * D units with GELU."""

    def __init__(self, dim: int, ratio: int, *, rngs: nnx.Rngs):
        self.fc1 = nnx.Linear(dim, ratio * dim, rngs=rngs)
        self.fc2 = nnx.Linear(ratio * dim, dim, rngs=rngs)

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.fc2(jax.nn.gelu(self.fc1(x)))
