"""The motion generator (the paper's first branch): an action-conditioned transformer VAE.

The paper does not detail it; this one follows ACTOR's design with the paper's blocks. The encoder is L x (SA, TA)
pooled to one vector, plus a learned per-action token, giving the mean and log-variance of z. The decoder maps (z,
action) to a code c, starts from learned frame-and-joint queries plus c plus a mix of K learned motion bases
weighted by c (so that c can shift phase and timing, not only scale), and refines them with L x (SA, TA) before a
linear map to positions.

``latent_prior="fitted"`` (ours; README, RESULTS.md) draws z from each action's Gaussian (``fit_prior``), which
training writes into the network at every checkpoint. Its mean and scale are parameters, so that checkpoints and
exports carry them; no loss reads them (zero gradient), so Adam leaves them as fitted.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.models.extractors import pool
from jaxstyle.models.extractors import StyleExtractor, run_blocks, sa_ta_blocks
from jaxstyle.nn.layers import low_pass


class MotionGenerator(nnx.Module):
    """Action label (+ z) -> motion [B, T, J, 3] (standardised positions)."""

    def __init__(self, cfg: ModelConfig, *, rngs: nnx.Rngs):
        self.cfg = cfg
        self.encoder = StyleExtractor(cfg, rngs=rngs)
        self.action_token = nnx.Embed(cfg.num_actions, cfg.dim, rngs=rngs)
        self.to_posterior = nnx.Linear(2 * cfg.dim, 2 * cfg.latent_dim, rngs=rngs)
        self.to_code = nnx.Linear(cfg.latent_dim + cfg.dim, cfg.dim, rngs=rngs)
        init = lambda shape: nnx.Param(0.02 * jax.random.normal(rngs.params(), shape))  # noqa: E731
        self.queries = init((cfg.frames, cfg.joints, cfg.dim))
        self.joint_code = init((cfg.joints, cfg.dim))
        self.to_weights = nnx.Linear(cfg.dim, cfg.decoder_bases, rngs=rngs)
        self.bases = init((cfg.decoder_bases, cfg.frames, cfg.joints, cfg.dim))
        self.decoder = sa_ta_blocks(cfg, rngs=rngs)
        self.out = nnx.Linear(cfg.dim, 3, rngs=rngs)
        if cfg.latent_prior == "fitted":  # N(0, I) for every action until the first fit
            self.prior_mean = nnx.Param(jnp.zeros((cfg.num_actions, cfg.latent_dim)))
            self.prior_scale = nnx.Param(jnp.tile(jnp.eye(cfg.latent_dim), (cfg.num_actions, 1, 1)))

    def encode(self, x: jax.Array, mask: jax.Array | None, action: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Posterior mean and log-variance [B, Z] of motions [B, T, J, 3] with actions [B]."""
        h = pool(self.encoder(x, mask), mask)
        stats = self.to_posterior(jnp.concatenate([h, self.action_token(action)], axis=-1))
        mean, log_var = jnp.split(stats, 2, axis=-1)
        return mean, jnp.clip(log_var, -12.0, 8.0)

    def decode(self, z: jax.Array, action: jax.Array, frames: int | None = None,
               mask: jax.Array | None = None) -> jax.Array:
        """Motions [B, T, J, 3] from latents [B, Z] and actions [B]."""
        frames = self.cfg.frames if frames is None else frames
        code = self.to_code(jnp.concatenate([z, self.action_token(action)], axis=-1))  # [B, D]
        h = (self.queries[...][:frames][None] + self.joint_code[...][None, None] + code[:, None, None, :]
             + jnp.einsum("bk,ktjd->btjd", self.to_weights(code), self.bases[...][:, :frames]))
        return self.out(run_blocks(self.decoder, h, mask))

    def __call__(self, x: jax.Array, mask: jax.Array | None, action: jax.Array,
                 key: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        """Reconstruction [B, T, J, 3], posterior mean and log-variance [B, Z]."""
        mean, log_var = self.encode(x, mask, action)
        z = mean + jnp.exp(0.5 * log_var) * jax.random.normal(key, mean.shape, mean.dtype)
        return self.decode(z, action, x.shape[1], mask), mean, log_var

    def sample(self, action: jax.Array, key: jax.Array, frames: int | None = None,
               mask: jax.Array | None = None) -> jax.Array:
        """New motions [B, T, J, 3] of actions [B], z drawn with `key` from the latent prior
        (N(0, I), or each action's fitted Gaussian); low-passed over time with ``model.sample_sigma``."""
        z = jax.random.normal(key, (action.shape[0], self.cfg.latent_dim))
        if self.cfg.latent_prior == "fitted":
            mean, scale = (jax.lax.stop_gradient(p[...][action]) for p in (self.prior_mean, self.prior_scale))
            z = mean + jnp.einsum("bij,bj->bi", scale, z)
        motion = self.decode(z, action, frames, mask)
        return low_pass(motion, mask, self.cfg.sample_sigma)


def fit_prior(mean: np.ndarray, log_var: np.ndarray, actions: np.ndarray,
              num_actions: int) -> tuple[np.ndarray, np.ndarray]:
    """Per action, the Gaussian with the moments of the mixture of posteriors N(mean_i, exp(log_var_i)).

    From the posteriors [N, Z] of training windows with actions [N]: the mean [A, Z] and a lower-triangular scale
    [A, Z, Z] (scale @ scale.T is the covariance: the spread of the posterior means plus the mean posterior
    variance, which keeps it positive definite however few windows an action has). An action without windows keeps
    N(0, I).
    """
    mean, var = np.asarray(mean, np.float64), np.exp(np.asarray(log_var, np.float64))
    z = mean.shape[1]
    means, scales = np.zeros((num_actions, z)), np.tile(np.eye(z), (num_actions, 1, 1))
    for a in range(num_actions):
        rows = np.flatnonzero(np.asarray(actions) == a)
        if len(rows) == 0:
            continue
        means[a] = mean[rows].mean(0)
        spread = mean[rows] - means[a]
        cov = spread.T @ spread / len(rows) + np.diag(var[rows].mean(0))
        scales[a] = np.linalg.cholesky(cov)
    return means.astype(np.float32), scales.astype(np.float32)
