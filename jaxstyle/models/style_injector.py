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
        self.output_residual = cfg.output_residual

    def __call__(self, content: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """With output_residual, `content` is [B, T, J, D + 3]: CF and the content's positions, to which
        the injector's output is added (the stylizer predicts a change of the content)."""
        h, base = (content[..., :-3], content[..., -3:]) if self.output_residual else (content, None)
        for block in self.blocks:
            h = block(h, style, mask)
        return self.out(h) if base is None else base + self.out(h)
