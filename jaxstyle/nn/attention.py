"""Multi-head self-attention over one axis, with an optional key mask."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx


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


def spatial_attention(attn: MultiHeadAttention, x: jax.Array) -> jax.Array:
    """Attention across the joints of each frame: x [B, T, J, D] -> [B, T, J, D]."""
    return attn(x)


def temporal_attention(attn: MultiHeadAttention, x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Attention across the valid frames of each joint: x [B, T, J, D], mask [B, T] -> [B, T, J, D]."""
    xt = jnp.swapaxes(x, 1, 2)  # [B, J, T, D]
    key_mask = None if mask is None else mask[:, None, :]
    return jnp.swapaxes(attn(xt, key_mask), 1, 2)
