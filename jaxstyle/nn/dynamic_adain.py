"""The style injection shared by TADA and SADA: AdaIN whose strength is gated by the local context."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.nn.adain import adain
from jaxstyle.nn.instance_norm import instance_norm, moments


class DynamicAdaIN(nnx.Module):
    """AdaIN of x [B, T, J, D] with (gamma, beta) from a style code [B, J, D], gated per position.

    n = IN(x) over `axis`; (gamma, beta) = Linear(style); g = sigmoid(W n + U style) in (0, 1);
    out = n * (1 + g * gamma) + g * beta. The gate g depends on each frame and
    joint, so the style is injected more strongly where the content calls for it.

    With `residual`, the content keeps its own statistics and the style edits
    them: out = x + g * (tanh(gamma) * (x - mean) + beta), mean over `axis`.
    The paper's form replaces the content's mean and spread along `axis` (over
    time: each joint's mean posture) with the style's; the residual form scales
    the content's deviations by 1 + g * tanh(gamma), between 0 and 2, and
    shifts them by g * beta, so a punch's guard survives a walk reference.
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


class PreNorms(nnx.Module):
    """The two LayerNorms before attention and MLP of a residual injection block (identity otherwise)."""

    def __init__(self, dim: int, enabled: bool, *, rngs: nnx.Rngs):
        self.norm1 = nnx.LayerNorm(dim, rngs=rngs) if enabled else None
        self.norm2 = nnx.LayerNorm(dim, rngs=rngs) if enabled else None

    def first(self, x: jax.Array) -> jax.Array:
        return self.norm1(x) if self.norm1 is not None else x

    def second(self, x: jax.Array) -> jax.Array:
        return self.norm2(x) if self.norm2 is not None else x
