"""The stylizer (the paper's second branch): style extractor + content extractor + style injector."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models import style_code
from jaxstyle.models.config import ModelConfig
from jaxstyle.models.extractors import ContentExtractor, StyleExtractor, pool
from jaxstyle.models.style_injector import StyleInjector


# Where the stylizer's parameters lived before it was built from parts: (path now, path then), within its tree.
LEGACY_PATHS = ((("style_code", "table"), ("style_table",)),
                (("style_code", "classifier"), ("style_classifier",)),
                (("style_injector", "path", "linear"), ("style_injector", "path_map")))


class ProjectionHead(nnx.Module):
    """Linear, GELU, linear: pooled features [B, D] -> [B, D] for a contrastive loss."""

    def __init__(self, dim: int, *, rngs: nnx.Rngs):
        self.fc1 = nnx.Linear(dim, dim, rngs=rngs)
        self.fc2 = nnx.Linear(dim, dim, rngs=rngs)

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.fc2(jax.nn.gelu(self.fc1(x)))


class Identity(nnx.Module):
    """x unchanged (the contrastive losses without a projection head, model.projection_head=False)."""

    def __call__(self, x: jax.Array) -> jax.Array:
        return x


class Stylizer(nnx.Module):
    """Transfers the style of a reference motion onto a content motion (standardised positions)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.style_extractor = StyleExtractor(cfg, rngs=rngs)
        self.content_extractor = ContentExtractor(cfg, rngs=rngs)
        self.style_injector = StyleInjector(cfg, rngs=rngs)
        self.output_residual = cfg.output_residual
        # Projection heads of the two contrastive losses (Khosla et al. 2020 use one too).
        head = ProjectionHead if cfg.projection_head else (lambda dim, rngs: Identity())
        self.style_head = head(cfg.dim, rngs=rngs)
        self.content_head = head(cfg.dim, rngs=rngs)
        # The style code part, called as style_code(sf, mask[, labels]) (jaxstyle/models/style_code.py).
        self.style_code = style_code.make(cfg, rngs=rngs)

    def style_features(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """SF [B, T, J, D] of reference motions [B, T, J, 3]."""
        return self.style_extractor(x, mask)

    def content_features(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """CF [B, T, J, D] of content motions [B, T, J, 3], as the injector takes it.

        With model.output_residual, CF also carries the content itself in 3 more channels ([B, T, J, D + 3]): the
        injector outputs content + a change.
        """
        cf = self.content_extractor(x, mask)
        return jnp.concatenate([cf, x], axis=-1) if self.output_residual else cf

    def content_channels(self, cf: jax.Array) -> jax.Array:
        """The learned part [B, T, J, D] of CF (without the carried content of output_residual)."""
        return cf[..., :-3] if self.output_residual else cf

    @staticmethod
    def pooled(features: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """Clip-level features [B, D] (what the contrastive losses compare)."""
        return pool(features, mask)

    def style_embedding(self, sf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """What the style contrastive loss compares: pooled SF [B, D], through the projection head."""
        return self.style_head(self.pooled(sf, mask))

    def content_embedding(self, cf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """What the content contrastive loss compares: pooled CF [B, D], through the projection head."""
        return self.content_head(self.pooled(self.content_channels(cf), mask))

    def inject(self, cf: jax.Array, code: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """Stylized motion [B, T, J, 3] from CF [B, T, J, D] and a style code [B, J, D]."""
        return self.style_injector(cf, code, mask)

    def __call__(self, content: jax.Array, content_mask: jax.Array | None, style: jax.Array,
                 style_mask: jax.Array | None) -> jax.Array:
        """Content [B, T, J, 3] in the style of `style` [B, T', J, 3] -> [B, T, J, 3]."""
        code = self.style_code(self.style_features(style, style_mask), style_mask)
        return self.inject(self.content_features(content, content_mask), code, content_mask)
