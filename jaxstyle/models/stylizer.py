"""The stylizer (the paper's second branch): style extractor + content extractor + style injector."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.models.content_extractor import ContentExtractor
from jaxstyle.models.pooling import pool, pool_time
from jaxstyle.models.style_extractor import StyleExtractor
from jaxstyle.models.style_injector import StyleInjector
from jaxstyle.nn import gradient_reversal


class ProjectionHead(nnx.Module):
    """Linear, GELU, linear: pooled features [B, D] -> [B, D] for a contrastive loss."""

    def __init__(self, dim: int, *, rngs: nnx.Rngs):
        self.fc1 = nnx.Linear(dim, dim, rngs=rngs)
        self.fc2 = nnx.Linear(dim, dim, rngs=rngs)

    def __call__(self, x: jax.Array) -> jax.Array:
        return self.fc2(jax.nn.gelu(self.fc1(x)))


class Adversary(nnx.Module):
    """Features [B, ...] (`in_features` values per sample) -> class logits [B, C] through a gradient
    reversal: the classifier learns to read the class from them while the network that made them learns
    to hide it (not in the paper). The action adversary reads the style path, the style adversary the
    content path."""

    def __init__(self, in_features: int, dim: int, num_classes: int, *, rngs: nnx.Rngs):
        self.fc1 = nnx.Linear(in_features, dim, rngs=rngs)
        self.fc2 = nnx.Linear(dim, num_classes, rngs=rngs)

    def __call__(self, code: jax.Array) -> jax.Array:
        return self.logits(gradient_reversal(code))

    def logits(self, x: jax.Array) -> jax.Array:
        """The classifier alone, without the reversal (loss.action_confusion trains it this way)."""
        return self.fc2(jax.nn.gelu(self.fc1(x.reshape(x.shape[0], -1))))


class Stylizer(nnx.Module):
    """Transfers the style of a reference motion onto a content motion (standardised positions)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.style_extractor = StyleExtractor(cfg, rngs=rngs)
        self.content_extractor = ContentExtractor(cfg, rngs=rngs)
        self.style_injector = StyleInjector(cfg, rngs=rngs)
        self.output_residual = cfg.output_residual
        # Projection heads of the two contrastive losses (Khosla et al. 2020 use one too).
        self.style_head = ProjectionHead(cfg.dim, rngs=rngs) if cfg.projection_head else None
        self.content_head = ProjectionHead(cfg.dim, rngs=rngs) if cfg.projection_head else None
        # style_source "label": a learned per-joint code per style label replaces the reference's
        # code (the supervised bound of the tables: content + target style label -> result).
        # style_pool "prototype": the same table, mixed by a style classifier's probabilities of the
        # reference (the code can only hold what tells the styles apart).
        self.label_source = cfg.style_source == "label"
        self.style_table = (nnx.Param(0.02 * jax.random.normal(rngs.params(), (cfg.num_styles, cfg.joints, cfg.dim)))
                            if self.label_source or cfg.style_pool == "prototype" else None)
        self.style_classifier = (nnx.Linear(cfg.dim, cfg.num_styles, rngs=rngs)
                                 if cfg.style_pool == "prototype" else None)
        # style_pool "global": the code is one D-vector per reference, decoded to [J, D] by a linear map
        # (a narrower path than the paper's per-joint average of SF).
        self.style_decoder = (nnx.Linear(cfg.dim, cfg.joints * cfg.dim, rngs=rngs)
                              if cfg.style_pool == "global" else None)
        # The adversary reads the style path's bottleneck: the style code, or with the prototype code
        # the classifier's pooled input (the code itself is then a mix of table rows).
        adversary_in = cfg.dim if cfg.style_pool == "prototype" else cfg.joints * cfg.dim
        self.action_adversary = (Adversary(adversary_in, cfg.dim, cfg.num_actions, rngs=rngs)
                                 if cfg.action_adversary else None)
        # The style adversary reads the pooled content features (what the content contrastive loss and
        # the action NCM read), so the content path learns to hold no style.
        self.style_adversary = (Adversary(cfg.dim, cfg.dim, cfg.num_styles, rngs=rngs)
                                if cfg.style_adversary else None)

    @property
    def label_conditioned(self) -> bool:
        return self.label_source

    def label_code(self, labels: jax.Array) -> jax.Array:
        """The learned style codes [B, J, D] of style labels [B] (label-conditioned stylizers, and the
        prototype code's table rows)."""
        return self.style_table[...][labels]

    def style_features(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """SF [B, T, J, D] of reference motions [B, T, J, 3]."""
        return self.style_extractor(x, mask)

    def content_features(self, x: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """CF [B, T, J, D] of content motions [B, T, J, 3], as the injector takes it.

        With model.output_residual, CF also carries the content itself in 3 more
        channels ([B, T, J, D + 3]): the injector outputs content + a change.
        """
        cf = self.content_extractor(x, mask)
        return jnp.concatenate([cf, x], axis=-1) if self.output_residual else cf

    def content_channels(self, cf: jax.Array) -> jax.Array:
        """The learned part [B, T, J, D] of CF (without the carried content of output_residual)."""
        return cf[..., :-3] if self.output_residual else cf

    def style_code(self, sf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """The style code [B, J, D]: SF averaged over the reference's valid frames (the paper); with
        model.style_pool "global" over frames and joints, then decoded per joint; with "prototype" the
        learned per-style codes weighed by the style classifier's probabilities."""
        if self.style_classifier is not None:
            weights = jax.nn.softmax(self.style_logits(sf, mask), axis=-1)
            return jnp.einsum("bs,sjd->bjd", weights, self.style_table[...])
        if self.style_decoder is None:
            return pool_time(sf, mask)
        return self.style_decoder(pool(sf, mask)).reshape(sf.shape[0], sf.shape[2], sf.shape[3])

    def style_logits(self, sf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """The prototype code's style logits [B, S] of SF (model.style_pool "prototype")."""
        return self.style_classifier(pool(sf, mask))

    def adversary_input(self, sf: jax.Array, mask: jax.Array | None, code: jax.Array) -> jax.Array:
        """What the action adversary reads: the style code [B, J, D]; with model.style_pool "prototype",
        the pooled SF [B, D] that the style classifier reads."""
        return self.pooled(sf, mask) if self.style_classifier is not None else code

    def action_logits(self, sf: jax.Array, mask: jax.Array | None, code: jax.Array) -> jax.Array:
        """The adversary's action logits [B, A] of ``adversary_input``, through the gradient reversal."""
        return self.action_adversary(self.adversary_input(sf, mask, code))

    def style_logits_of_content(self, cf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """The style adversary's logits [B, S] of the pooled content features, through the gradient reversal."""
        return self.style_adversary(self.pooled(self.content_channels(cf), mask))

    @staticmethod
    def pooled(features: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """Clip-level features [B, D] (what the contrastive losses compare)."""
        return pool(features, mask)

    def style_embedding(self, sf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """What the style contrastive loss compares: pooled SF [B, D], through the projection head if any."""
        pooled = self.pooled(sf, mask)
        return self.style_head(pooled) if self.style_head is not None else pooled

    def content_embedding(self, cf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """What the content contrastive loss compares: pooled CF [B, D], through the projection head if any."""
        pooled = self.pooled(self.content_channels(cf), mask)
        return self.content_head(pooled) if self.content_head is not None else pooled

    def inject(self, cf: jax.Array, style_code: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """Stylized motion [B, T, J, 3] from CF [B, T, J, D] and a style code [B, J, D]."""
        return self.style_injector(cf, style_code, mask)

    def __call__(self, content: jax.Array, content_mask: jax.Array | None, style: jax.Array,
                 style_mask: jax.Array | None) -> jax.Array:
        """Content [B, T, J, 3] in the style of `style` [B, T', J, 3] -> [B, T, J, 3]."""
        code = self.style_code(self.style_features(style, style_mask), style_mask)
        return self.inject(self.content_features(content, content_mask), code, content_mask)
