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

    The normalised features replace the stream (no un-normalised residual),
    so per-sample statistics do not pass through.
    """

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, rngs: nnx.Rngs):
        self.in1 = ChannelAffine(dim)
        self.in2 = ChannelAffine(dim)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        x = self.in1(instance_norm(x, JOINTS))
        x = x + spatial_attention(self.attn, x)
        x = self.in2(instance_norm(x, JOINTS))
        return x + self.mlp(x)
