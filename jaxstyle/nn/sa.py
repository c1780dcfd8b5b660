"""SA: spatial attention block (self-attention across the joints of each frame, then an MLP)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.attention import MultiHeadAttention, spatial_attention
from jaxstyle.nn.mlp import MLP


class SA(nnx.Module):
    """x + SpatialAttention(x), then + MLP; pre-LayerNorm when `layer_norm`. [B, T, J, D] -> same."""

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, layer_norm: bool = True, rngs: nnx.Rngs):
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norm1 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None
        self.norm2 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        del mask  # each frame attends within itself; padded frames are masked downstream
        h = self.norm1(x) if self.norm1 is not None else x
        x = x + spatial_attention(self.attn, h)
        h = self.norm2(x) if self.norm2 is not None else x
        return x + self.mlp(h)
