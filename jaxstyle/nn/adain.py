"""Adaptive instance normalisation (AdaIN)."""

from __future__ import annotations

import jax

from jaxstyle.nn.instance_norm import instance_norm


def adain(x: jax.Array, gamma: jax.Array, beta: jax.Array, axis: int,
          mask: jax.Array | None = None, eps: float = 1e-5) -> jax.Array:
    """Instance-normalised x [B, T, J, D] (over `axis`), scaled by gamma and shifted by beta.

    gamma and beta broadcast against x, e.g. [B, 1, J, D] style statistics.
    """
    return instance_norm(x, axis, mask, eps) * gamma + beta
