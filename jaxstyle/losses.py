"""Losses: the supervised contrastive loss (style and content), reconstruction, KL, content preservation.

All are pure functions of arrays; frames past a clip's length are masked out.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import optax


def l2_normalize(x: jax.Array, eps: float = 1e-8) -> jax.Array:
    """Rows of x [B, D] scaled to unit length."""
    return x * jax.lax.rsqrt(jnp.maximum(jnp.sum(x * x, axis=-1, keepdims=True), eps * eps))


def supervised_contrastive(features: jax.Array, labels: jax.Array, temperature: float,
                           valid: jax.Array | None = None) -> jax.Array:
    """Supervised contrastive loss (Khosla et al. 2020, L_out) of features [B, D] with labels [B].

    For each anchor i with at least one positive (another valid sample with the same label): -1/|P(i)| sum_{p in
    P(i)} log softmax_{a != i}(z_i . z_a / tau)_p on L2-normalised z; averaged over those anchors. `valid` [B]
    excludes samples entirely (e.g. padding of a batch).
    """
    z = l2_normalize(features)
    b = z.shape[0]
    valid = jnp.ones((b,), bool) if valid is None else valid.astype(bool)
    logits = (z @ z.T) / temperature
    not_self = ~jnp.eye(b, dtype=bool)
    pair_ok = not_self & valid[:, None] & valid[None, :]
    logits = jnp.where(pair_ok, logits, -1e9)
    log_prob = logits - jax.nn.logsumexp(logits, axis=1, keepdims=True)
    positive = pair_ok & (labels[:, None] == labels[None, :])
    n_pos = jnp.sum(positive, axis=1)
    per_anchor = -jnp.sum(jnp.where(positive, log_prob, 0.0), axis=1) / jnp.maximum(n_pos, 1)
    has_pos = (n_pos > 0) & valid
    return jnp.sum(jnp.where(has_pos, per_anchor, 0.0)) / jnp.maximum(jnp.sum(has_pos), 1)


def masked_mse(prediction: jax.Array, target: jax.Array, mask: jax.Array) -> jax.Array:
    """Mean squared error of [B, T, ...] arrays over the valid frames of mask [B, T]."""
    w = mask.astype(prediction.dtype).reshape(mask.shape + (1,) * (prediction.ndim - 2))
    per_frame = jnp.square(prediction - target) * w
    count = jnp.maximum(jnp.sum(w) * (prediction.size // (mask.size)), 1.0)
    return jnp.sum(per_frame) / count


def reconstruction(prediction: jax.Array, target: jax.Array, mask: jax.Array,
                   velocity_weight: float = 0.0, scale: jax.Array | None = None) -> jax.Array:
    """Masked MSE of positions [B, T, J, 3], plus `velocity_weight` x the MSE of frame-to-frame differences.

    `scale` [J, 3] weighs each coordinate's error (both terms) before squaring.
    """
    if scale is not None:
        prediction, target = prediction * scale, target * scale
    loss = masked_mse(prediction, target, mask)
    if velocity_weight:
        vmask = mask[:, 1:] & mask[:, :-1]
        loss = loss + velocity_weight * masked_mse(jnp.diff(prediction, axis=1), jnp.diff(target, axis=1), vmask)
    return loss


def cross_entropy(logits: jax.Array, labels: jax.Array) -> jax.Array:
    """Mean softmax cross-entropy of logits [B, C] against integer labels [B]."""
    return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(logits, labels))


def kl_divergence(mean: jax.Array, log_var: jax.Array) -> jax.Array:
    """KL(N(mean, exp(log_var)) || N(0, I)) summed over [B, Z] latent dimensions, averaged over the batch."""
    return jnp.mean(0.5 * jnp.sum(jnp.square(mean) + jnp.exp(log_var) - 1.0 - log_var, axis=-1))


def content_preservation(content_features_out: jax.Array, content_features_in: jax.Array,
                         mask: jax.Array) -> jax.Array:
    """Masked MSE between the content features of a stylized motion and of its content input."""
    return masked_mse(content_features_out, content_features_in, mask)
