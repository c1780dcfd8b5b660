"""Style injector: L x (TADA, SADA) inject SF into CF, then a linear map to positions (paper eq. 3, 20)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.nn import SADA, TADA


class StyleInjector(nnx.Module):
    """CF [B, T, J, D], style code [B, J, D], mask [B, T] -> motion [B, T, J, 3] (standardised)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        blocks = []
        residual = cfg.injection == "residual"
        for _ in range(cfg.depth):
            if cfg.temporal:
                blocks.append(TADA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, residual=residual, rngs=rngs))
            if cfg.spatial:
                blocks.append(SADA(cfg.dim, cfg.heads, cfg.mlp_ratio, residual=residual, rngs=rngs))
        self.blocks = nnx.List(blocks)
        self.out = nnx.Linear(cfg.dim, 3, rngs=rngs)

    def __call__(self, content: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        h = content
        for block in self.blocks:
            h = block(h, style, mask)
        return self.out(h)
