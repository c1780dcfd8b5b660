"""The layers of the blocks: masked instance norm and AdaIN, MLP, embeddings, attention, dynamic AdaIN; and a
masked low-pass over time of any [B, T, ...] array (the generator's samples)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

TIME, JOINTS = 1, 2  # axes of [B, T, J, D] features


def moments(x: jax.Array, axis: int, mask: jax.Array | None = None) -> tuple[jax.Array, jax.Array]:
    """Mean and variance of x [B, T, J, D] over `axis`; over TIME only the valid frames of `mask` [B, T]."""
    if mask is None or axis != TIME:
        mean = jnp.mean(x, axis=axis, keepdims=True)
        var = jnp.mean(jnp.square(x - mean), axis=axis, keepdims=True)
        return mean, var
    w = mask.astype(x.dtype)[:, :, None, None]
    count = jnp.maximum(jnp.sum(w, axis=axis, keepdims=True), 1.0)
    mean = jnp.sum(x * w, axis=axis, keepdims=True) / count
    var = jnp.sum(jnp.square(x - mean) * w, axis=axis, keepdims=True) / count
    return mean, var


def low_pass(x: jax.Array, mask: jax.Array | None, sigma: float) -> jax.Array:
    """x [B, T, ...] low-passed over TIME: each valid frame of `mask` [B, T] becomes the mean of the valid frames
    within 3 `sigma` of it (as scipy.ndimage rounds the radius), weighed by a Gaussian of standard deviation `sigma`
    frames and renormalised, so that edges and padding pull nothing in and an affine map of x (the standardisation)
    commutes with it. Padded frames keep their values; `sigma` 0 returns x."""
    if sigma <= 0:
        return x
    radius = max(int(3.0 * sigma + 0.5), 1)
    offsets = np.arange(x.shape[1])[None, :] - np.arange(x.shape[1])[:, None]  # [to, from]
    kernel = np.where(np.abs(offsets) <= radius, np.exp(-0.5 * (offsets / sigma) ** 2), 0.0)
    valid = jnp.ones(x.shape[:2], bool) if mask is None else mask.astype(bool)
    w = jnp.asarray(kernel, x.dtype)[None] * valid[:, None, :].astype(x.dtype)
    w = w / jnp.maximum(w.sum(-1, keepdims=True), jnp.finfo(x.dtype).tiny)
    out = jnp.einsum("bst,bt...->bs...", w, x)
    return jnp.where(valid.reshape(valid.shape + (1,) * (x.ndim - 2)), out, x)


def instance_norm(x: jax.Array, axis: int, mask: jax.Array | None = None, eps: float = 1e-5) -> jax.Array:
    """x [B, T, J, D] with zero mean and unit variance per sample and channel along `axis` (see moments)."""
    mean, var = moments(x, axis, mask)
    return (x - mean) * jax.lax.rsqrt(var + eps)


def adain(x: jax.Array, gamma: jax.Array, beta: jax.Array, axis: int,
          mask: jax.Array | None = None, eps: float = 1e-5) -> jax.Array:
    """instance_norm(x) * gamma + beta; gamma and beta broadcast against x, e.g. [B, 1, J, D]."""
    return instance_norm(x, axis, mask, eps) * gamma + beta


class ChannelAffine(nnx.Module):
    """x [..., D] * scale [D] + shift [D], starting at the identity."""

    def __init__(self, dim: int):
        self.scale = nnx.Param(jnp.ones((dim,)))
        self.shift = nnx.Param(jnp.zeros((dim,)))

    def __call__(self, x: jax.Array) -> jax.Array:
        return x * self.scale[...] + self.shift[...]


class MLP(nnx.Module):
    """x [..., D] -> [..., D] through a hidden layer of `ratio` * D units with GELU."""

    def __init__(self, dim: int, ratio: int, *, rngs: nnx.Rngs):
        self.fc1 = nnx.Linear(dim, ratio * dim, rngs=rngs)
        self.fc2 = nnx.Linear(ratio * dim, dim, rngs=rngs)

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.fc2(jax.nn.gelu(self.fc1(x)))


class JointEmbedding(nnx.Module):
    """Positions [B, T, J, 3] -> features [B, T, J, D]: a linear map plus a learnable per-joint embedding."""

    def __init__(self, joints: int, dim: int, *, rngs: nnx.Rngs):
        self.linear = nnx.Linear(3, dim, rngs=rngs)
        self.spatial = nnx.Param(0.02 * jax.random.normal(rngs.params(), (joints, dim)))

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.linear(x) + self.spatial[...]


class TemporalEmbedding(nnx.Module):
    """Adds a learnable per-frame embedding [T_max, D] to features [B, T, J, D] (T <= T_max)."""

    def __init__(self, frames: int, dim: int, *, rngs: nnx.Rngs):
        self.frames = frames
        self.table = nnx.Param(0.02 * jax.random.normal(rngs.params(), (frames, dim)))

    def __call__(self, x: jax.Array) -> jax.Array:
        t = x.shape[1]
        if t > self.frames:
            raise ValueError(f"a clip of {t} frames is longer than the model's window of {self.frames}")
        return x + self.table[...][:t][None, :, None, :]


class MultiHeadAttention(nnx.Module):
    """Self-attention over the second-to-last axis of x [..., S, D] with `heads` heads."""

    def __init__(self, dim: int, heads: int, *, rngs: nnx.Rngs):
        if dim % heads:
            raise ValueError(f"model.dim ({dim}) must be a multiple of model.heads ({heads})")
        self.heads = heads
        self.qkv = nnx.Linear(dim, 3 * dim, rngs=rngs)
        self.out = nnx.Linear(dim, dim, rngs=rngs)

    def __call__(self, x: jax.Array, key_mask: jax.Array | None = None) -> jax.Array:
        """x [..., S, D]; key_mask broadcastable to [..., S] (True: the key may be attended)."""
        *lead, s, d = x.shape
        h = self.heads
        # [..., S, 3, H, c] -> three [..., H, S, c]: batched matmuls with the sequence axis
        # second-to-last are several times faster on CPU than the equivalent einsum.
        qkv = jnp.moveaxis(self.qkv(x).reshape(*lead, s, 3, h, d // h), -4, -2)
        q, k, v = qkv[..., 0, :, :, :], qkv[..., 1, :, :, :], qkv[..., 2, :, :, :]
        logits = (q @ jnp.swapaxes(k, -1, -2)) * (1.0 / np.sqrt(d // h))
        if key_mask is not None:
            keep = jnp.broadcast_to(key_mask, tuple(lead) + (s,))[..., None, None, :]
            logits = jnp.where(keep, logits, jnp.finfo(x.dtype).min)
        y = jax.nn.softmax(logits, axis=-1) @ v  # [..., H, S, c]
        return self.out(jnp.moveaxis(y, -3, -2).reshape(*lead, s, d))


def temporal_attention(attn: MultiHeadAttention, x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Attention across the valid frames of each joint: x [B, T, J, D], mask [B, T] -> [B, T, J, D]."""
    xt = jnp.swapaxes(x, 1, 2)  # [B, J, T, D]
    key_mask = None if mask is None else mask[:, None, :]
    return jnp.swapaxes(attn(xt, key_mask), 1, 2)


class DynamicAdaIN(nnx.Module):
    """The style injection of TADA and SADA: AdaIN of x [B, T, J, D] from a style code [B, J, D], gated.

    n = IN(x) over `axis`; (gamma, beta) = Linear(style); g = sigmoid(W n + U style), per frame and joint; out = n *
    (1 + g * gamma) + g * beta. This replaces the content's mean and spread along `axis` (over
    time: each joint's mean posture) with the style's. With `residual` the content keeps its statistics:
    out = x + g * (tanh(gamma) * (x - mean) + beta), so its deviations are scaled by between 0 and 2 and a punch's
    guard survives a walk reference.
    """

    def __init__(self, dim: int, axis: int, *, residual: bool = False, rngs: nnx.Rngs):
        self.axis = axis
        self.residual = residual
        self.to_gamma_beta = nnx.Linear(dim, 2 * dim, rngs=rngs)
        self.gate_content = nnx.Linear(dim, dim, rngs=rngs)
        self.gate_style = nnx.Linear(dim, dim, use_bias=False, rngs=rngs)

    def __call__(self, x: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        gamma, beta = jnp.split(self.to_gamma_beta(style)[:, None], 2, axis=-1)  # [B, 1, J, D] each
        gate = jax.nn.sigmoid(self.gate_content(instance_norm(x, self.axis, mask))
                              + self.gate_style(style)[:, None])
        if self.residual:
            mean, _ = moments(x, self.axis, mask)
            return x + gate * (jnp.tanh(gamma) * (x - mean) + beta)
        return adain(x, 1.0 + gate * gamma, gate * beta, self.axis, mask)


def maybe(norm: nnx.Module | None, x: jax.Array) -> jax.Array:
    return norm(x) if norm is not None else x


class PreNorms(nnx.Module):
    """The two LayerNorms before attention and MLP of a residual injection block (identity otherwise)."""

    def __init__(self, dim: int, enabled: bool, *, rngs: nnx.Rngs):
        self.norm1 = nnx.LayerNorm(dim, rngs=rngs) if enabled else None
        self.norm2 = nnx.LayerNorm(dim, rngs=rngs) if enabled else None

    def first(self, x: jax.Array) -> jax.Array:
        return maybe(self.norm1, x)

    def second(self, x: jax.Array) -> jax.Array:
        return maybe(self.norm2, x)
