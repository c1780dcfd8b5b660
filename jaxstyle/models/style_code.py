"""The style code [B, J, D] that the injector puts into the content: one part, picked by config.

Every part is called as ``part(sf, mask, labels)``: the reference's style features SF [B, T, J, D], its frame mask
[B, T] and its style labels [B] (None at inference from a reference clip). The parts with a learned code per style
(``per_style``; their ``rows``) can restyle to a style named alone.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.models.extractors import pool, pool_time


class JointPool(nnx.Module):
    """model.style_pool "joint", the paper's code: SF [B, T, J, D] -> its mean over valid frames [B, J, D]."""

    def __call__(self, sf: jax.Array, mask: jax.Array | None = None, labels: jax.Array | None = None) -> jax.Array:
        return pool_time(sf, mask)


class _Table(nnx.Module):
    """A learned code [J, D] per style label."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.table = nnx.Param(0.02 * jax.random.normal(rngs.params(), (cfg.num_styles, cfg.joints, cfg.dim)))

    def rows(self, labels: jax.Array) -> jax.Array:
        """The codes [B, J, D] of style labels [B]."""
        return self.table[...][labels]


class LabelCode(_Table):
    """model.style_source "label", the supervised bound: the table row of the style label (SF is not read)."""

    def __call__(self, sf: jax.Array, mask: jax.Array | None = None, labels: jax.Array | None = None) -> jax.Array:
        if labels is None:
            raise ValueError("model.style_source='label' takes its style code from a style label, not a reference")
        return self.rows(labels)


class Prototype(_Table):
    """model.style_pool "prototype": the table's rows weighed by a linear style classifier's probabilities of the
    reference's pooled SF, so the code holds what tells the styles apart, not the reference's action or posture."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        super().__init__(cfg, rngs=rngs)
        self.classifier = nnx.Linear(cfg.dim, cfg.num_styles, rngs=rngs)

    def logits(self, sf: jax.Array, mask: jax.Array | None = None) -> jax.Array:
        """Style logits [B, S] of SF (what loss.style_class trains)."""
        return self.classifier(pool(sf, mask))

    def __call__(self, sf: jax.Array, mask: jax.Array | None = None, labels: jax.Array | None = None) -> jax.Array:
        weights = jax.nn.softmax(self.logits(sf, mask), axis=-1)
        return jnp.einsum("bs,sjd->bjd", weights, self.table[...])


def per_style(model) -> bool:
    """Whether the style-code part of config.model (or a ModelConfig) holds a learned code per style."""
    return model.style_source == "label" or model.style_pool == "prototype"


def make(cfg: ModelConfig, *, rngs: nnx.Rngs) -> nnx.Module:
    """The style-code part of a model config."""
    if cfg.style_source == "label":
        return LabelCode(cfg, rngs=rngs)
    return Prototype(cfg, rngs=rngs) if cfg.style_pool == "prototype" else JointPool()

