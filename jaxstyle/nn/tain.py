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
    """+ pos; IN over valid frames, + TemporalAttention; IN over valid frames, + MLP. [B, T, J, D] -> same.

    `residual` as in SAIN: False (default) lets only normalised features
    through; True feeds the normalised features to attention and MLP and keeps
    the un-normalised stream, so the clip's amplitudes (speed, bounce) reach CF.
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, frames: int, *, residual: bool = False,
                 rngs: nnx.Rngs):
        self.pos = TemporalEmbedding(frames, dim, rngs=rngs)
        self.residual = residual
        self.in1 = ChannelAffine(dim)
        self.in2 = ChannelAffine(dim)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        x = self.pos(x)
        h = self.in1(instance_norm(x, TIME, mask))
        x = (x if self.residual else h) + temporal_attention(self.attn, h, mask)
        h = self.in2(instance_norm(x, TIME, mask))
        return (x if self.residual else h) + self.mlp(h)
