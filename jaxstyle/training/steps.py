"""The two train steps, each a pure jitted function (params, opt_state, batch, key) -> (params, opt_state, metrics),
and the train chunk: consecutive steps of every branch in one jitted call (``lax.scan``).

The loss of each branch is in jaxstyle/training/terms.py (``LOSSES``); the running average of the weights
(train.ema) is here.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import optax
from flax import nnx

from jaxstyle.training import state
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.terms import LOSSES


def make_optimizer(learning_rate: float, grad_clip: float) -> optax.GradientTransformation:
    """Adam at a fixed learning rate (paper: 1e-3) after global-norm clipping at `grad_clip` (none when <= 0)."""
    max_norm = grad_clip if grad_clip > 0 else float("inf")
    return optax.chain(optax.clip_by_global_norm(max_norm), optax.adam(learning_rate))


def make_train_step(branch: str, graphdef: nnx.GraphDef, tx: optax.GradientTransformation,
                    cfg: LossConfig, jit: bool = True):
    """The jitted train step of `branch` ("generator" or "stylizer"):
    (params, opt_state, batch, key) -> (params, opt_state, metrics)."""
    loss_fn = LOSSES[branch]

    def step(params, opt_state, batch, key):
        (loss, terms), grads = jax.value_and_grad(lambda p: loss_fn(graphdef, p, batch, key, cfg),
                                                  has_aux=True)(params)
        updates, opt_state = tx.update(grads, opt_state, params)
        params = optax.apply_updates(params, updates)
        return params, opt_state, {**terms, "loss": loss, "grad_norm": optax.tree.norm(grads)}

    return jax.jit(step, donate_argnums=(0, 1)) if jit else step


@functools.lru_cache(maxsize=16)
def train_chunk_for(graphdefs: tuple[tuple[str, nnx.GraphDef], ...], learning_rate: float, grad_clip: float,
                    cfg: LossConfig, seed: int, ema: float = 0.0):
    """(optimizer, jitted chunk) of the (branch, graphdef) pairs, cached: one config compiles once a process."""
    tx = make_optimizer(learning_rate, grad_clip)
    return tx, make_train_chunk(dict(graphdefs), tx, cfg, seed, ema)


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


def make_train_chunk(graphdefs: dict[str, nnx.GraphDef], tx: optax.GradientTransformation, cfg: LossConfig,
                     seed: int, ema: float = 0.0):
    """One jitted call running consecutive train steps of every branch: (state, batches, steps) -> (state, metrics).

    ``state`` is {branch: {"params", "opt_state"}} (donated); ``batches`` a batch whose arrays have a leading chunk
    axis [K, B, ...]; ``steps`` [K] the step numbers. Step s of a branch uses the key fold_in(branch_key(seed,
    branch), s), so a chunk computes exactly what K single steps would. ``metrics`` are {branch: {term: [K]}}, left
    on the device. With ``ema`` (train.ema) each branch's state also holds "ema", the running average of its weights
    (``averaged``), which the steps themselves never read.
    """
    singles = {b: make_train_step(b, graphdef, tx, cfg, jit=False) for b, graphdef in graphdefs.items()}

    def one_step(train_state, xs):
        batch, step = xs
        new, metrics = {}, {}
        for branch, single in singles.items():
            key = jax.random.fold_in(state.branch_key(seed, branch), step)
            params, opt_state, metrics[branch] = single(train_state[branch]["params"],
                                                        train_state[branch]["opt_state"], batch, key)
            new[branch] = {"params": params, "opt_state": opt_state}
            if ema:
                new[branch]["ema"] = averaged(train_state[branch]["ema"], params, step, ema)
        return new, metrics

    def chunk(train_state, batches, steps):
        return jax.lax.scan(one_step, train_state, (batches, steps))

    return jax.jit(chunk, donate_argnums=0)
