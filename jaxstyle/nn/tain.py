"""TAIN: temporal attention with instance normalisation over time (removes per-clip statistics, i.e. style)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.affine import ChannelAffine
from jaxstyle.nn.attention import MultiHeadAttention, temporal_attention
from jaxstyle.nn.embedding import TemporalEmbedding
from jaxstyle.nn.instance_norm import TIME, instance_norm
from jaxstyle.nn.mlp import MLP


class TAIN(nnx.Module):
    """+ pos; IN over valid frames, + TemporalAttention; IN over valid frames, + MLP. [B, T, J, D] -> same."""

    def __init__(self, dim: int, heads: int, mlp_ratio: int, frames: int, *, rngs: nnx.Rngs):
        self.pos = TemporalEmbedding(frames, dim, rngs=rngs)
        self.in1 = ChannelAffine(dim)
        self.in2 = ChannelAffine(dim)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        x = self.pos(x)
        x = self.in1(instance_norm(x, TIME, mask))
        x = x + temporal_attention(self.attn, x, mask)
        x = self.in2(instance_norm(x, TIME, mask))
        return x + self.mlp(x)
