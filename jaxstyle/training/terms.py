"""The stylizer's loss terms: one function per term, registered under the name of its weight, ``loss.<name>``.

``stylizer_loss`` adds the terms whose weight is non-zero, in the order they are registered here. A new term is one
function decorated with ``@term("name")`` and one option ``loss.name`` in jaxstyle/config.py.

A batch is a dict of arrays: ``motion`` [B, T, J, 3] standardised positions, ``mask`` [B, T], ``style`` [B] and
``action`` [B] labels (and, for loss.pair, ``target`` and ``target_valid``). Batches come from the balanced sampler
in 2 x 2 squares (s, a), (s, a'), (s', a), (s', a'); the partner functions below pick, for every window, another
window of its square.
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle import losses
from jaxstyle.training.losses_config import LossConfig

Batch = dict[str, jax.Array]


def _square_partner(batch_size: int, within: tuple[int, int, int, int]) -> jnp.ndarray:
    """Index of each window's partner, `within` giving the partner's place inside its square of four."""
    slot = jnp.arange(batch_size)
    return (slot // 4) * 4 + jnp.asarray(within)[slot % 4]


def partner_in_square(batch_size: int) -> jnp.ndarray:
    """The (s', a) / (s, a) partner: same action, other style."""
    return _square_partner(batch_size, (2, 3, 0, 1))


def same_style_partner(batch_size: int) -> jnp.ndarray:
    """The (s, a') / (s', a') partner: same style, other action."""
    return _square_partner(batch_size, (1, 0, 3, 2))


def cross_partner(batch_size: int) -> jnp.ndarray:
    """The (s', a') / (s, a) partner: other style and other action."""
    return _square_partner(batch_size, (3, 2, 1, 0))


class Context:
    """What the terms of one batch share, each computed once when a term first asks for it."""

    def __init__(self, model, batch: Batch, cfg: LossConfig):
        self.model, self.batch, self.cfg = model, batch, cfg
        self.x, self.m = batch["motion"], batch["mask"]
        self.scale = cfg.position_scale(self.x.shape[2])

    @functools.cached_property
    def sf(self) -> jax.Array:
        return self.model.style_features(self.x, self.m)

    @functools.cached_property
    def cf(self) -> jax.Array:
        return self.model.content_features(self.x, self.m)

    @functools.cached_property
    def code(self) -> jax.Array:
        """Each window's own style code; with loss.teacher_code, mixed with its label's table row."""
        code = self.model.style_code(self.sf, self.m, self.batch["style"])
        if self.cfg.teacher_code:
            share = self.cfg.teacher_code
            code = share * self.model.style_code.rows(self.batch["style"]) + (1.0 - share) * code
        return code

    @functools.cached_property
    def restyled(self) -> jax.Array:
        """x restyled with the code of its square's other-style, other-action window."""
        return self.model.inject(self.cf, self.code[cross_partner(self.x.shape[0])], self.m)

    def recon(self, prediction: jax.Array, target: jax.Array, mask: jax.Array) -> jax.Array:
        return losses.reconstruction(prediction, target, mask, self.cfg.velocity, self.scale)


TERMS: dict[str, Callable[[Context], jax.Array]] = {}


def term(name: str):
    """Registers a loss term under the name of its weight in config.loss."""
    def register(fn):
        TERMS[name] = fn
        return fn
    return register


@term("recon")
def recon(c: Context) -> jax.Array:
    """Self-reconstruction: x from its own content features and style code (paper eq. 21)."""
    return c.recon(c.model.inject(c.cf, c.code, c.m), c.x, c.m)


@term("style_con")
def style_con(c: Context) -> jax.Array:
    """Supervised contrastive loss of the pooled style features on the style labels."""
    return losses.supervised_contrastive(c.model.style_embedding(c.sf, c.m), c.batch["style"], c.cfg.temperature)


@term("content_con")
def content_con(c: Context) -> jax.Array:
    """Supervised contrastive loss of the pooled content features on the action labels."""
    return losses.supervised_contrastive(c.model.content_embedding(c.cf, c.m), c.batch["action"],
                                         c.cfg.temperature)


@term("style_swap")
def style_swap(c: Context) -> jax.Array:
    """The code of a same-style window of another action must rebuild x as well as x's own code does: the
    code may carry style, but not the action or the posture of its window."""
    return c.recon(c.model.inject(c.cf, c.code[same_style_partner(c.x.shape[0])], c.m), c.x, c.m)


@term("style_class")
def style_class(c: Context) -> jax.Array:
    """Cross-entropy of the prototype code's style classifier against each window's style label."""
    return losses.cross_entropy(c.model.style_code.logits(c.sf, c.m), c.batch["style"])


@term("pair")
def pair(c: Context) -> jax.Array:
    """The restyled window against the same content performed in the reference's style (``target``, where
    ``target_valid``; jaxstyle/data/pairs.py)."""
    return c.recon(c.restyled, c.batch["target"], c.m & c.batch["target_valid"][:, None])


@term("style_cycle")
def style_cycle(c: Context) -> jax.Array:
    """The style code of the restyled window against the reference's code (held fixed)."""
    reference = c.code[cross_partner(c.x.shape[0])]
    cycled = c.model.style_code(c.model.style_features(c.restyled, c.m), c.m)
    return jnp.mean(jnp.square(cycled - jax.lax.stop_gradient(reference)))


@term("content_pre")
def content_pre(c: Context) -> jax.Array:
    """Content preservation: x restyled with its square's same-action window's code keeps x's content
    features (ablations c, f, g)."""
    transferred = c.model.inject(c.cf, c.code[partner_in_square(c.x.shape[0])], c.m)
    model = c.model
    return losses.content_preservation(model.content_channels(model.content_features(transferred, c.m)),
                                       model.content_channels(c.cf), c.m)


def stylizer_loss(graphdef: nnx.GraphDef, params: nnx.State, batch: Batch, key: jax.Array,
                  cfg: LossConfig) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Total loss and its terms for the stylizer branch: every registered term with a non-zero weight."""
    del key  # the stylizer is deterministic
    check_weights(cfg)
    c = Context(nnx.merge(graphdef, params, copy=True), batch, cfg)
    terms, total = {}, None
    for name, fn in TERMS.items():
        weight = getattr(cfg, name)
        if weight:
            terms[name] = fn(c)
            total = weight * terms[name] if total is None else total + weight * terms[name]
    return total, terms


def check_weights(cfg: LossConfig) -> None:
    """ValueError unless some stylizer term has a non-zero weight."""
    if not any(getattr(cfg, name) for name in TERMS):
        raise ValueError("every stylizer loss weight is 0: set at least one of "
                         + ", ".join(f"loss.{n}" for n in TERMS))


def generator_loss(graphdef: nnx.GraphDef, params: nnx.State, batch: Batch, key: jax.Array,
                   cfg: LossConfig) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Total loss and its terms for the motion generator (VAE) branch."""
    model = nnx.merge(graphdef, params, copy=True)
    x, m = batch["motion"], batch["mask"]
    recon_x, mean, log_var = model(x, m, batch["action"], key)
    terms = {"recon": losses.reconstruction(recon_x, x, m, cfg.velocity),
             "kl": losses.kl_divergence(mean, log_var)}
    return cfg.gen_recon * terms["recon"] + cfg.kl * terms["kl"], terms


LOSSES: dict[str, Callable] = {"generator": generator_loss, "stylizer": stylizer_loss}
