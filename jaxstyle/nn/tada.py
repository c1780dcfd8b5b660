"""TADA: temporally adaptive dynamic attention (style injection by gated AdaIN over time, then temporal attention)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.attention import MultiHeadAttention, temporal_attention
from jaxstyle.nn.dynamic_adain import DynamicAdaIN, PreNorms
from jaxstyle.nn.embedding import TemporalEmbedding
from jaxstyle.nn.instance_norm import TIME
from jaxstyle.nn.mlp import MLP


class TADA(nnx.Module):
    """+ pos; h = DynamicAdaIN_time(x, style); h + TemporalAttention(h); + MLP. [B, T, J, D] -> same.

    `residual` as in SADA: the residual injection, with pre-LayerNorm before attention and MLP.
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, frames: int, *, residual: bool = False,
                 rngs: nnx.Rngs):
        self.pos = TemporalEmbedding(frames, dim, rngs=rngs)
        self.adain = DynamicAdaIN(dim, TIME, residual=residual, rngs=rngs)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norms = PreNorms(dim, residual, rngs=rngs)

    def __call__(self, x: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """x [B, T, J, D] content features, style [B, J, D] style code, mask [B, T]."""
        h = self.adain(self.pos(x), style, mask)
        h = h + temporal_attention(self.attn, self.norms.first(h), mask)
        return h + self.mlp(self.norms.second(h))
