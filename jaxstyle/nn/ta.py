"""TA: temporal attention block (temporal embedding, self-attention across frames, then an MLP)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.attention import MultiHeadAttention, temporal_attention
from jaxstyle.nn.embedding import TemporalEmbedding
from jaxstyle.nn.mlp import MLP


class TA(nnx.Module):
    """x + pos; x + TemporalAttention(x) over valid frames; + MLP. [B, T, J, D] -> same."""

    def __init__(self, dim: int, heads: int, mlp_ratio: int, frames: int, *, layer_norm: bool = True,
                 rngs: nnx.Rngs):
        self.pos = TemporalEmbedding(frames, dim, rngs=rngs)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norm1 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None
        self.norm2 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        x = self.pos(x)
        h = self.norm1(x) if self.norm1 is not None else x
        x = x + temporal_attention(self.attn, h, mask)
        h = self.norm2(x) if self.norm2 is not None else x
        return x + self.mlp(h)
