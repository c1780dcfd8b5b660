"""SADA: spatially adaptive dynamic attention (style injection by gated AdaIN over joints, then spatial attention)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.attention import MultiHeadAttention, spatial_attention
from jaxstyle.nn.dynamic_adain import DynamicAdaIN, PreNorms
from jaxstyle.nn.instance_norm import JOINTS
from jaxstyle.nn.mlp import MLP


class SADA(nnx.Module):
    """h = DynamicAdaIN_joints(x, style); h + SpatialAttention(h); + MLP. [B, T, J, D] -> same.

    With `residual` (the residual injection, whose stream is not re-normalised by
    the AdaIN), attention and MLP read a LayerNorm of the stream (pre-norm).
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, residual: bool = False, rngs: nnx.Rngs):
        self.adain = DynamicAdaIN(dim, JOINTS, residual=residual, rngs=rngs)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norms = PreNorms(dim, residual, rngs=rngs)

    def __call__(self, x: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """x [B, T, J, D] content features, style [B, J, D] style code, mask [B, T]."""
        h = self.adain(x, style, mask)
        h = h + spatial_attention(self.attn, self.norms.first(h))
        return h + self.mlp(self.norms.second(h))
