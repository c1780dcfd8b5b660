"""SAIN: spatial attention with instance normalisation (removes per-frame statistics, i.e. style)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.affine import ChannelAffine
from jaxstyle.nn.attention import MultiHeadAttention, spatial_attention
from jaxstyle.nn.instance_norm import JOINTS, instance_norm
from jaxstyle.nn.mlp import MLP


class SAIN(nnx.Module):
    """IN over joints, + SpatialAttention; IN over joints, + MLP. [B, T, J, D] -> same.

    By default the normalised features replace the stream (no un-normalised
    residual), so per-sample statistics do not pass through. With
    `residual=True` the normalisation only feeds the attention and the MLP
    (like a pre-norm block) and the stream keeps its statistics.
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, residual: bool = False, rngs: nnx.Rngs):
        self.residual = residual
        self.in1 = ChannelAffine(dim)
        self.in2 = ChannelAffine(dim)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        h = self.in1(instance_norm(x, JOINTS))
        x = (x if self.residual else h) + spatial_attention(self.attn, h)
        h = self.in2(instance_norm(x, JOINTS))
        return (x if self.residual else h) + self.mlp(h)
