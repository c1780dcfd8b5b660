"""The motion generator (the paper's first branch): an action-conditioned transformer VAE.

The paper does not detail it; this one follows ACTOR's design with the
paper's blocks. The encoder is L x (SA, TA) pooled to one vector, plus a
learned per-action token, giving the mean and log-variance of z. The decoder
maps (z, action) to a code c, starts from learned frame-and-joint queries plus
c plus a mix of K learned motion bases weighted by c (so that c can shift
phase and timing, not only scale), and refines them with L x (SA, TA) before
a linear map to positions. Sampling z ~ N(0, I) gives different motions of one action.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx

from jaxstyle.models.config import ModelConfig
from jaxstyle.models.pooling import pool
from jaxstyle.models.style_extractor import StyleExtractor, run_blocks, sa_ta_blocks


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
        """New motions [B, T, J, 3] of actions [B], z drawn from N(0, I) with `key`."""
        z = jax.random.normal(key, (action.shape[0], self.cfg.latent_dim))
        return self.decode(z, action, frames, mask)
