"""The two extractors of the stylizer (paper eq. 1, 2), their stacks of blocks, and masked pooling.

Style extractor: L x (SA, TA) on a real reference motion -> style features SF. Content extractor: L x (SAIN, TAIN)
on a content motion -> content features CF. Both map motions [B, T, J, 3] (standardised positions) and a frame mask
[B, T] to features [B, T, J, D].
"""

from __future__ import annotations

from typing import Callable

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.nn import SA, SAIN, TA, TAIN, JointEmbedding


def stack(cfg: ModelConfig, spatial: Callable[[], nnx.Module], temporal: Callable[[], nnx.Module],
          temporal_first: bool = False) -> nnx.List:
    """L x (spatial, temporal) blocks (or only one kind, per cfg.blocks), in order; built in that order."""
    kinds = [(cfg.spatial, spatial), (cfg.temporal, temporal)]
    blocks = []
    for _ in range(cfg.depth):
        blocks += [make() for used, make in (kinds[::-1] if temporal_first else kinds) if used]
    return nnx.List(blocks)


def sa_ta_blocks(cfg: ModelConfig, *, rngs: nnx.Rngs) -> nnx.List:
    """L x (SA, TA), as the style extractor and the generator's decoder use them."""
    return stack(cfg, lambda: SA(cfg.dim, cfg.heads, cfg.mlp_ratio, layer_norm=cfg.layer_norm, rngs=rngs),
                 lambda: TA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, layer_norm=cfg.layer_norm, rngs=rngs))


def run_blocks(blocks: nnx.List, h: jax.Array, *args) -> jax.Array:
    for block in blocks:
        h = block(h, *args)
    return h


class StyleExtractor(nnx.Module):
    """Motion [B, T, J, 3], mask [B, T] -> SF [B, T, J, D]."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.embed = JointEmbedding(cfg.joints, cfg.dim, rngs=rngs)
        self.blocks = sa_ta_blocks(cfg, rngs=rngs)

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        return run_blocks(self.blocks, self.embed(x), mask)


class ContentExtractor(nnx.Module):
    """Motion [B, T, J, 3], mask [B, T] -> CF [B, T, J, D]; with model.content_residual the blocks keep the
    un-normalised stream (instance normalisation only before attention and MLP)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.embed = JointEmbedding(cfg.joints, cfg.dim, rngs=rngs)
        residual = cfg.content_residual
        self.blocks = stack(cfg, lambda: SAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, residual=residual, rngs=rngs),
                            lambda: TAIN(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, residual=residual,
                                         rngs=rngs))

    def __call__(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        return run_blocks(self.blocks, self.embed(x), mask)


def pool_time(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Mean over the valid frames: [B, T, J, D] -> [B, J, D]."""
    if mask is None:
        return jnp.mean(x, axis=1)
    w = mask.astype(x.dtype)[:, :, None, None]
    return jnp.sum(x * w, axis=1) / jnp.maximum(jnp.sum(w, axis=1), 1.0)


def pool(x: jax.Array, mask: jax.Array | None) -> jax.Array:
    """Mean over valid frames and all joints: [B, T, J, D] -> [B, D]."""
    return jnp.mean(pool_time(x, mask), axis=1)
