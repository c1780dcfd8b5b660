"""Style extractor: L x (SA, TA) on a real reference motion -> style features SF (paper eq. 1)."""

from __future__ import annotations

import jax
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.nn import SA, TA, JointEmbedding


def sa_ta_blocks(cfg: ModelConfig, *, rngs: nnx.Rngs) -> nnx.List:
    """L x (SA, TA) (or only one kind, per cfg.blocks), in order."""
    blocks = []
    for _ in range(cfg.depth):
        if cfg.spatial:
            blocks.append(SA(cfg.dim, cfg.heads, cfg.mlp_ratio, layer_norm=cfg.layer_norm, rngs=rngs))
        if cfg.temporal:
            blocks.append(TA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, layer_norm=cfg.layer_norm,
                             rngs=rngs))
    return nnx.List(blocks)


def run_blocks(blocks: nnx.List, h: jax.Array, mask: jax.Array | None) -> jax.Array:
    for block in blocks:
        h = block(h, mask)
    return h


class StyleExtractor(nnx.Module):
    """Motion [B, T, J, 3] (standardised positions), mask [B, T] -> SF [B, T, J, D]."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.embed = JointEmbedding(cfg.joints, cfg.dim, rngs=rngs)
        self.blocks = sa_ta_blocks(cfg, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        return run_blocks(self.blocks, self.embed(x), mask)
