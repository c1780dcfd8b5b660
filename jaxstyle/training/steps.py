"""The two train steps, each a pure jitted function (params, opt_state, batch, key) -> (params, opt_state, metrics),
and the train chunk: consecutive steps of every branch in one jitted call (``lax.scan``).

A batch is a dict of arrays: ``motion`` [B, T, J, 3] standardised positions,
``mask`` [B, T], ``style`` [B] and ``action`` [B] labels. Batches come from the
balanced sampler in 2 x 2 squares; the content-preservation loss pairs every
window with the other style of its square (same action, other style).
"""

from __future__ import annotations

import functools
from typing import Callable

import jax
import jax.numpy as jnp
import optax
from flax import nnx

from jaxstyle import losses, skeleton
from jaxstyle.training import state
from jaxstyle.training.losses_config import LossConfig

Batch = dict[str, jax.Array]


def _square_partner(batch_size: int, within: tuple[int, int, int, int]) -> jnp.ndarray:
    """Index of each window's partner, `within` giving the partner's place inside its square of four."""
    slot = jnp.arange(batch_size)
    return (slot // 4) * 4 + jnp.asarray(within)[slot % 4]


def partner_in_square(batch_size: int) -> jnp.ndarray:
    """For windows laid out as (s,a), (s,a'), (s',a), (s',a') per square: the (s', a) / (s, a) partner."""
    return _square_partner(batch_size, (2, 3, 0, 1))


def same_style_partner(batch_size: int) -> jnp.ndarray:
    """For the same square layout: the (s, a') / (s', a') partner, same style and another action."""
    return _square_partner(batch_size, (1, 0, 3, 2))


def cross_partner(batch_size: int) -> jnp.ndarray:
    """For the same square layout: the (s', a') / (s, a) partner, other style and other action."""
    return _square_partner(batch_size, (3, 2, 1, 0))


def stylizer_loss(graphdef: nnx.GraphDef, params: nnx.State, batch: Batch, key: jax.Array,
                  cfg: LossConfig) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Total loss and its terms for the stylizer branch."""
    del key  # the stylizer is deterministic
    model = nnx.merge(graphdef, params, copy=True)
    x, m = batch["motion"], batch["mask"]
    sf = model.style_features(x, m)
    cf = model.content_features(x, m)
    code = model.label_code(batch["style"]) if model.label_conditioned else model.style_code(sf, m)
    if cfg.teacher_code:  # the prototype code: its table row of each reference's own label, mixed in
        code = cfg.teacher_code * model.label_code(batch["style"]) + (1.0 - cfg.teacher_code) * code
    scale = cfg.position_scale(x.shape[2])
    terms = {"recon": losses.reconstruction(model.inject(cf, code, m), x, m, cfg.velocity, scale, cfg.root_path)}
    total = cfg.recon * terms["recon"]
    if cfg.style_con:
        terms["style_con"] = losses.supervised_contrastive(model.style_embedding(sf, m), batch["style"],
                                                           cfg.temperature)
        total = total + cfg.style_con * terms["style_con"]
    if cfg.content_con:
        terms["content_con"] = losses.supervised_contrastive(model.content_embedding(cf, m), batch["action"],
                                                             cfg.temperature)
        total = total + cfg.content_con * terms["content_con"]
    if cfg.style_swap:
        # The style code of a same-style window of another action must rebuild x as well as x's own
        # code does: the code may carry style, but not the action or the posture of its window.
        swapped = model.inject(cf, code[same_style_partner(x.shape[0])], m)
        terms["style_swap"] = losses.reconstruction(swapped, x, m, cfg.velocity, scale, cfg.root_path)
        total = total + cfg.style_swap * terms["style_swap"]
    if cfg.style_class:
        terms["style_class"] = losses.cross_entropy(model.style_logits(sf, m), batch["style"])
        total = total + cfg.style_class * terms["style_class"]
    if cfg.style_adversary:
        terms["style_adversary"] = losses.cross_entropy(model.style_logits_of_content(cf, m), batch["style"])
        total = total + cfg.style_adversary * terms["style_adversary"]
    if cfg.action_adversary or cfg.action_confusion:
        adversary = _adversary_terms(model, sf, m, code, batch["action"], cfg)
        terms.update(adversary)
        total = total + (cfg.action_adversary or cfg.action_confusion) * sum(adversary.values())
    restyle = ("pair", "style_cycle", "style_consistency", "foot_contact", "restyled_class")
    if any(getattr(cfg, t) for t in restyle):
        terms.update(_restyle_terms(model, batch, cf, code, cfg))
        total = total + sum(getattr(cfg, t) * terms[t] for t in restyle if t in terms)
    if cfg.content_pre:
        partner = partner_in_square(x.shape[0])
        transferred = model.inject(cf, code[partner], m)
        terms["content_pre"] = losses.content_preservation(
            model.content_channels(model.content_features(transferred, m)), model.content_channels(cf), m)
        total = total + cfg.content_pre * terms["content_pre"]
    return total, terms


def _adversary_terms(model, sf: jax.Array, m: jax.Array, code: jax.Array, action: jax.Array,
                     cfg: LossConfig) -> dict[str, jax.Array]:
    """The action adversary's terms (one of loss.action_adversary, loss.action_confusion is on).

    action_adversary: its cross-entropy through the gradient reversal (the style extractor climbs
    what the classifier descends). With action_confusion the classifier learns on the features held
    fixed, and the extractor is pushed towards the classifier (held fixed) finding every action
    equally likely (action_confusion: the cross-entropy against the uniform distribution), so it
    cannot win by making the classifier confidently wrong.
    """
    if cfg.action_adversary:
        return {"action_adversary": losses.cross_entropy(model.action_logits(sf, m, code), action)}
    features = model.adversary_input(sf, m, code)
    learned = model.action_adversary.logits(jax.lax.stop_gradient(features))
    adv_def, adv_state = nnx.split(model.action_adversary)
    held = nnx.merge(adv_def, jax.lax.stop_gradient(adv_state)).logits(features)
    return {"action_adversary": losses.cross_entropy(learned, action),
            "action_confusion": -jnp.mean(jax.nn.log_softmax(held, axis=-1))}


def _restyle_terms(model, batch: Batch, cf: jax.Array, code: jax.Array, cfg: LossConfig) -> dict[str, jax.Array]:
    """Terms on x restyled with the code of its square's other-style, other-action window.

    pair: the restyled window against the same content performed in that style
    (``batch["target"]``, where ``batch["target_valid"]``). style_cycle: the
    style code of the restyled window against the reference's code (held fixed),
    so the result must carry the reference's style as the style extractor sees it.
    style_consistency: x restyled with the code of its square's other-style window
    of its own action must equal x restyled with the reference's code: two clips of
    one style and different actions give one result.
    foot_contact: the restyled window's feet stay still where the content's are
    planted (``batch["contacts"]``).
    restyled_class: the prototype classifier's cross-entropy on the restyled window (held fixed)
    against the reference's style label.
    """
    x, m = batch["motion"], batch["mask"]
    ref_code = code[cross_partner(x.shape[0])]
    restyled = model.inject(cf, ref_code, m)
    terms = {}
    if cfg.pair:
        valid = m & batch["target_valid"][:, None]
        terms["pair"] = losses.reconstruction(restyled, batch["target"], valid, cfg.velocity,
                                              cfg.position_scale(x.shape[2]), cfg.root_path)
    if cfg.style_cycle:
        cycled = model.style_code(model.style_features(restyled, m), m)
        terms["style_cycle"] = jnp.mean(jnp.square(cycled - jax.lax.stop_gradient(ref_code)))
    if cfg.style_consistency:
        other = model.inject(cf, code[partner_in_square(x.shape[0])], m)
        terms["style_consistency"] = losses.reconstruction(restyled, other, m, 0.0, cfg.position_scale(x.shape[2]))
    if cfg.foot_contact:
        terms["foot_contact"] = losses.foot_skate(cfg.positions(restyled), batch["contacts"], m, skeleton.FOOT_JOINTS)
    if cfg.restyled_class:
        held = jax.lax.stop_gradient(restyled)
        terms["restyled_class"] = losses.cross_entropy(model.style_logits(model.style_features(held, m), m),
                                                       batch["style"][cross_partner(x.shape[0])])
    return terms


def generator_loss(graphdef: nnx.GraphDef, params: nnx.State, batch: Batch, key: jax.Array,
                   cfg: LossConfig) -> tuple[jax.Array, dict[str, jax.Array]]:
    """Total loss and its terms for the motion generator (VAE) branch."""
    model = nnx.merge(graphdef, params, copy=True)
    x, m = batch["motion"], batch["mask"]
    recon, mean, log_var = model(x, m, batch["action"], key)
    terms = {"recon": losses.reconstruction(recon, x, m, cfg.velocity),
             "kl": losses.kl_divergence(mean, log_var)}
    return cfg.gen_recon * terms["recon"] + cfg.kl * terms["kl"], terms


LOSSES: dict[str, Callable] = {"generator": generator_loss, "stylizer": stylizer_loss}


CLIP_SCOPES = ("global", "module")


def make_optimizer(learning_rate: float, grad_clip: float, clip_scope: str = "global") -> optax.GradientTransformation:
    """Adam at a fixed learning rate (paper: 1e-3) after norm clipping at `grad_clip` (none when <= 0);
    train.lr_decay scales the rate step by step in the train chunk (``rate_factor``), not here.

    `clip_scope` "global" clips the gradient of all parameters by its norm; "module" clips each
    top-level module's gradient (the style extractor, the content extractor, the injector, the style
    table, ...) by its own norm, so one module's large gradient does not shrink the others' steps.
    The chain has the same state structure in every form, so a run can be resumed with clipping
    switched on or off or its scope changed.
    """
    if clip_scope not in CLIP_SCOPES:
        raise ValueError(f"train.clip_scope must be one of {', '.join(CLIP_SCOPES)}, got {clip_scope!r}")
    max_norm = grad_clip if grad_clip > 0 else float("inf")
    clip = optax.clip_by_global_norm(max_norm) if clip_scope == "global" else _clip_each_module(max_norm)
    return optax.chain(clip, optax.adam(learning_rate))


def _clip_each_module(max_norm: float) -> optax.GradientTransformation:
    """Norm clipping applied to each top-level entry of the gradient tree on its own."""
    clip = optax.clip_by_global_norm(max_norm)

    def update(updates, opt_state, params=None):
        del params
        leaves, treedef = jax.tree_util.tree_flatten_with_path(updates)
        groups: dict[object, list[int]] = {}
        for i, (path, _) in enumerate(leaves):
            groups.setdefault(path[0] if path else None, []).append(i)
        clipped = [leaf for _, leaf in leaves]
        for members in groups.values():
            parts, _ = clip.update([clipped[i] for i in members], optax.EmptyState())
            for i, part in zip(members, parts):
                clipped[i] = part
        return jax.tree_util.tree_unflatten(treedef, clipped), opt_state

    return optax.GradientTransformation(optax.init_empty_state, update)


def make_train_step(branch: str, graphdef: nnx.GraphDef, tx: optax.GradientTransformation,
                    cfg: LossConfig, jit: bool = True, compute_dtype=None):
    """The jitted train step of `branch` ("generator" or "stylizer"):
    (params, opt_state, batch, key[, lr_scale]) -> (params, opt_state, metrics), where `lr_scale` (a
    scalar, train.lr_decay's factor of the step) scales the learning rate.

    With `compute_dtype` (e.g. bfloat16) the loss runs on parameters and motion cast to it, while the
    parameters, gradients and optimizer state stay float32 (mixed precision); None computes in float32.
    """
    loss_fn = LOSSES[branch]

    def loss_of(params, batch, key):
        if compute_dtype is not None:
            params = jax.tree.map(lambda a: a.astype(compute_dtype), params)
            batch = {**batch, "motion": batch["motion"].astype(compute_dtype)}
        return loss_fn(graphdef, params, batch, key, cfg)

    def step(params, opt_state, batch, key, lr_scale=None):
        (loss, terms), grads = jax.value_and_grad(lambda p: loss_of(p, batch, key), has_aux=True)(params)
        updates, opt_state = tx.update(grads, opt_state, params)
        if lr_scale is not None:  # Adam's update is linear in its rate, so this scales the rate
            updates = jax.tree.map(lambda u: u * lr_scale, updates)
        params = optax.apply_updates(params, updates)
        return params, opt_state, {**terms, "loss": loss, "grad_norm": optax.tree.norm(grads)}

    return jax.jit(step, donate_argnums=(0, 1)) if jit else step


@functools.lru_cache(maxsize=16)
def train_chunk_for(graphdefs: tuple[tuple[str, nnx.GraphDef], ...], learning_rate: float, grad_clip: float,
                    clip_scope: str, cfg: LossConfig, seed: int, decay: tuple[int, int] | None = None,
                    ema: float = 0.0):
    """(optimizer, jitted chunk) of the (branch, graphdef) pairs; cached, so runs of one config in a process
    compile once."""
    tx = make_optimizer(learning_rate, grad_clip, clip_scope)
    return tx, make_train_chunk(dict(graphdefs), tx, cfg, seed, decay, ema)


def check_ema(ema: float) -> float:
    """train.ema, the running average's decay per step: 0 (off, the paper's) or in (0, 1)."""
    if not 0.0 <= ema < 1.0:
        raise ValueError(f"train.ema is the running average's decay per step, 0 (off) or between 0 and 1 "
                         f"(e.g. 0.999); got {ema}")
    return ema


def ema_weight(step: jax.Array, ema: float) -> jax.Array:
    """The share of the old average kept after `step`: train.ema, but (1 + step) / (10 + step) while that is
    smaller, so the first steps' weights (the random start among them) soon leave the average."""
    return jnp.minimum(ema, (1.0 + step) / (10.0 + step))


def start_average(params: nnx.State) -> nnx.State:
    """A running average that starts at `params` (a copy: the train chunk donates both buffers)."""
    return jax.tree.map(jnp.copy, params)


def averaged(average: nnx.State, params: nnx.State, step: jax.Array, ema: float) -> nnx.State:
    """The running average of the weights after `step`, whose new weights are `params`."""
    keep = ema_weight(step.astype(jnp.float32), ema)
    return jax.tree.map(lambda a, p: keep * a + (1.0 - keep) * p, average, params)


def decay_window(num_steps: int, share: float) -> tuple[int, int] | None:
    """(first, end) steps of the rate's decay over the last `share` of `num_steps` (train.lr_decay);
    None for a fixed rate (share 0, the paper's)."""
    if not 0.0 <= share <= 1.0:
        raise ValueError(f"train.lr_decay is the share of the steps over which the rate decays, from 0 to 1; "
                         f"got {share}")
    length = int(round(share * num_steps))
    return (num_steps - length, num_steps) if length > 0 else None


def rate_factor(step: jax.Array, decay: tuple[int, int]) -> jax.Array:
    """The learning rate's factor at `step`: 1 before the window, then a half cosine down towards 0."""
    first, end = decay
    progress = jnp.clip((step - first) / (end - first), 0.0, 1.0)
    return 0.5 * (1.0 + jnp.cos(jnp.pi * progress))


def make_train_chunk(graphdefs: dict[str, nnx.GraphDef], tx: optax.GradientTransformation, cfg: LossConfig,
                     seed: int, decay: tuple[int, int] | None = None, ema: float = 0.0):
    """One jitted call running consecutive train steps of every branch: (state, batches, steps) -> (state, metrics).

    ``state`` is {branch: {"params", "opt_state"}} (donated); ``batches`` a batch
    whose arrays have a leading chunk axis [K, B, ...]; ``steps`` [K] the step
    numbers. Step s of a branch uses the key fold_in(branch_key(seed, branch), s),
    so a chunk computes exactly what K single steps would. ``metrics`` are
    {branch: {term: [K]}}, left on the device. With ``decay`` (``decay_window``) the rate of step s
    is scaled by ``rate_factor(s, decay)``; without it the steps are the fixed-rate ones. With ``ema``
    (train.ema) each branch's state also holds "ema", the running average of its weights (``averaged``),
    which the steps themselves never read.
    """
    singles = {b: make_train_step(b, graphdef, tx, cfg, jit=False) for b, graphdef in graphdefs.items()}

    def one_step(train_state, xs):
        batch, step = xs
        new, metrics = {}, {}
        scale = None if decay is None else rate_factor(step, decay)
        for branch, single in singles.items():
            key = jax.random.fold_in(state.branch_key(seed, branch), step)
            params, opt_state, metrics[branch] = single(train_state[branch]["params"],
                                                        train_state[branch]["opt_state"], batch, key, scale)
            new[branch] = {"params": params, "opt_state": opt_state}
            if ema:
                new[branch]["ema"] = averaged(train_state[branch]["ema"], params, step, ema)
        return new, metrics

    def chunk(train_state, batches, steps):
        return jax.lax.scan(one_step, train_state, (batches, steps))

    return jax.jit(chunk, donate_argnums=0)
