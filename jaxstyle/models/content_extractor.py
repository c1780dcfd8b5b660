"""Content extractor: L x (SAIN, TAIN) on a content motion -> content features CF (paper eq. 2)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.nn import SAIN, TAIN, JointEmbedding


class ContentExtractor(nnx.Module):
    """Motion [B, T, J, 3] (standardised positions), mask [B, T] -> CF [B, T, J, D]."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.embed = JointEmbedding(cfg.joints, cfg.dim, rngs=rngs)
        blocks = []
        for _ in range(cfg.depth):
            if cfg.spatial:
                blocks.append(SAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, residual=cfg.content_residual, rngs=rngs))
            if cfg.temporal:
                blocks.append(TAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, residual=cfg.content_residual,
                                   rngs=rngs))
        self.blocks = nnx.List(blocks)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        h = self.embed(x)
        for block in self.blocks:
            h = block(h, mask)
        return h
