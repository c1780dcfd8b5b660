"""SA, SAIN, SADA attend across the joints of each frame; TA, TAIN, TADA add a temporal embedding first and
attend across the valid frames of each joint. SAIN/TAIN instance-normalise (removing per-sample statistics, i.e.
style); SADA/TADA inject a style code by DynamicAdaIN. Attribute names are parameter paths."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.nn.layers import (JOINTS, MLP, TIME, ChannelAffine, DynamicAdaIN, MultiHeadAttention, PreNorms,
                                TemporalEmbedding, instance_norm, maybe, temporal_attention)


def _attend(attn: MultiHeadAttention, h: jax.Array, axis: int, mask: jax.Array | None) -> jax.Array:
    if axis == JOINTS:
        return attn(h)  # each frame attends within itself; padded frames are masked downstream
    return temporal_attention(attn, h, mask)


class _Temporal:
    """The T form of an S block: the same layers after a TemporalEmbedding `pos` (built first), over TIME."""

    axis = TIME

    def __init__(self, dim: int, heads: int, mlp_ratio: int, frames: int, *, rngs: nnx.Rngs, **kw):
        self.pos = TemporalEmbedding(frames, dim, rngs=rngs)
        super().__init__(dim, heads, mlp_ratio, rngs=rngs, **kw)

    def __call__(self, x: jax.Array, *args) -> jax.Array:
        return super().__call__(self.pos(x), *args)


class SA(nnx.Module):
    """x + Attention(x), then + MLP; pre-LayerNorm when `layer_norm`. [B, T, J, D], mask [B, T] -> same."""

    axis = JOINTS

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, layer_norm: bool = True, rngs: nnx.Rngs):
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norm1 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None
        self.norm2 = nnx.LayerNorm(dim, rngs=rngs) if layer_norm else None

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        x = x + _attend(self.attn, maybe(self.norm1, x), self.axis, mask)
        return x + self.mlp(maybe(self.norm2, x))


class SAIN(nnx.Module):
    """IN, + Attention; IN, + MLP. [B, T, J, D], mask [B, T] -> same.

    By default the normalised features replace the stream, so per-sample statistics do not pass through. With
    `residual` the normalisation only feeds attention and MLP and the stream keeps its statistics (so the clip's
    amplitudes, speed and bounce, reach CF).
    """

    axis = JOINTS

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, residual: bool = False, rngs: nnx.Rngs):
        self.residual = residual
        self.in1 = ChannelAffine(dim)
        self.in2 = ChannelAffine(dim)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        h = self.in1(instance_norm(x, self.axis, mask))
        x = (x if self.residual else h) + _attend(self.attn, h, self.axis, mask)
        h = self.in2(instance_norm(x, self.axis, mask))
        return (x if self.residual else h) + self.mlp(h)


class SADA(nnx.Module):
    """h = DynamicAdaIN(x, style); h + Attention(h); + MLP. x [B, T, J, D], style [B, J, D], mask [B, T].

    With `residual` (the residual injection, whose stream the AdaIN does not re-normalise), attention and MLP read a
    LayerNorm of the stream.
    """

    axis = JOINTS

    def __init__(self, dim: int, heads: int, mlp_ratio: int, *, residual: bool = False, rngs: nnx.Rngs):
        self.adain = DynamicAdaIN(dim, self.axis, residual=residual, rngs=rngs)
        self.attn = MultiHeadAttention(dim, heads, rngs=rngs)
        self.mlp = MLP(dim, mlp_ratio, rngs=rngs)
        self.norms = PreNorms(dim, residual, rngs=rngs)

    def __call__(self, x: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        h = self.adain(x, style, mask)
        h = h + _attend(self.attn, self.norms.first(h), self.axis, mask)
        return h + self.mlp(self.norms.second(h))


class TA(_Temporal, SA):
    pass


class TAIN(_Temporal, SAIN):
    pass


class TADA(_Temporal, SADA):
    pass
