"""Style injector: L x (TADA, SADA) inject SF into CF, then a linear map to positions (paper eq. 3, 20)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.models.extractors import pool, run_blocks, stack
from jaxstyle.nn import SADA, TADA


class StyleInjector(nnx.Module):
    """CF [B, T, J, D], style code [B, J, D], mask [B, T] -> motion [B, T, J, 3] (standardised)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        residual = cfg.injection == "residual"  # the paper's AdaIN replaces the content's statistics
        self.blocks = stack(cfg, lambda: SADA(cfg.dim, cfg.heads, cfg.mlp_ratio, residual=residual, rngs=rngs),
                            lambda: TADA(cfg.dim, cfg.heads, cfg.mlp_ratio, cfg.frames, residual=residual,
                                         rngs=rngs), temporal_first=True)
        self.out = nnx.Linear(cfg.dim, 3, rngs=rngs)
        self.output_residual = cfg.output_residual
        self.path = PathMap(cfg.dim, rngs=rngs) if cfg.path_transform else KeepPath()

    def __call__(self, content: jax.Array, style: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """With output_residual, `content` is [B, T, J, D + 3]: CF and the content's positions, to which
        the injector's output is added (the stylizer predicts a change of the content)."""
        h, base = (content[..., :-3], content[..., -3:]) if self.output_residual else (content, None)
        h = run_blocks(self.blocks, h, style, mask)
        if base is None:
            return self.out(h)
        return self.path(base, h, mask) + self.out(h)


class KeepPath(nnx.Module):
    """The content's root path as it is (model.path_transform off)."""

    def __call__(self, base: jax.Array, h: jax.Array, mask: jax.Array | None) -> jax.Array:
        return base


class PathMap(nnx.Module):
    """model.path_transform: the content's root ground path turned and stretched about its first frame by a
    2x2 map per window, zero at the start (the identity), read from the injected features of the first frame (the
    pivot, whose pose sets the window's placement) and of all."""

    def __init__(self, dim: int, *, rngs: nnx.Rngs):
        self.linear = nnx.Linear(2 * dim, 4, kernel_init=nnx.initializers.zeros, rngs=rngs)

    def __call__(self, base: jax.Array, h: jax.Array, mask: jax.Array | None) -> jax.Array:
        summary = jnp.concatenate([jnp.mean(h[:, 0], axis=1), pool(h, mask)], axis=-1)
        return self.mapped_path(base, self.linear(summary))
    @staticmethod
    def mapped_path(base: jax.Array, change: jax.Array) -> jax.Array:
        """`base` [B, T, J, 3] with its root's x/z path mapped by I + change ([B, 4], row-major 2x2) about its
        first frame, where the canonical placement puts the root at the origin: there a linear map of the path in
        file units is one of the standardised path, so a turn and a change of pace are both one such map."""
        ground = base[:, :, 0, ::2]                                    # [B, T, 2]: root x, z
        start = ground[:, :1]
        matrix = jnp.eye(2, dtype=base.dtype) + change.reshape(-1, 2, 2)
        moved = start + jnp.einsum("bij,btj->bti", matrix, ground - start)
        return base.at[:, :, 0, 0].set(moved[..., 0]).at[:, :, 0, 2].set(moved[..., 1])
