"""The GRU action classifier of Action2Motion, whose 30-d layer gives the FID/Diversity/Multimodality features.

It reads the output at a clip's last valid frame (as in ACTOR); the initial hidden state is drawn from N(0, I) with
an explicit PRNG key, as Action2Motion's initHidden does.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
from flax import nnx


class GRULayer(nnx.Module):
    """One GRU layer (PyTorch's gate layout): [B, T, in] and h0 [B, H] -> outputs [B, T, H]."""

    def __init__(self, in_features: int, hidden: int, *, rngs: nnx.Rngs):
        self.hidden = hidden
        self.input = nnx.Linear(in_features, 3 * hidden, rngs=rngs)
        self.recurrent = nnx.Linear(hidden, 3 * hidden, rngs=rngs)

    def __call__(self, x: jax.Array, h0: jax.Array) -> jax.Array:
        h = self.hidden
        xi = jnp.swapaxes(self.input(x), 0, 1)  # [T, B, 3H]
        w, b = self.recurrent.kernel[...], self.recurrent.bias[...]

        def step(state, xt):
            hh = state @ w + b
            r = jax.nn.sigmoid(xt[:, :h] + hh[:, :h])
            z = jax.nn.sigmoid(xt[:, h:2 * h] + hh[:, h:2 * h])
            n = jnp.tanh(xt[:, 2 * h:] + r * hh[:, 2 * h:])
            new = (1.0 - z) * n + z * state
            return new, new

        _, ys = jax.lax.scan(step, h0, xi)
        return jnp.swapaxes(ys, 0, 1)


class GRUClassifier(nnx.Module):
    """Motion [B, T, J, 3] (+ valid lengths [B], key) -> (30-d features [B, 30], logits [B, classes])."""

    def __init__(self, joints: int, classes: int, hidden: int = 128, layers: int = 2,
                 feature_dim: int = 30, *, rngs: nnx.Rngs):
        self.hidden = hidden
        dims = [joints * 3] + [hidden] * layers
        self.layers = nnx.List([GRULayer(dims[i], dims[i + 1], rngs=rngs) for i in range(layers)])
        self.to_features = nnx.Linear(hidden, feature_dim, rngs=rngs)
        self.to_logits = nnx.Linear(feature_dim, classes, rngs=rngs)

    def __call__(self, x: jax.Array, lengths: jax.Array, key: jax.Array) -> tuple[jax.Array, jax.Array]:
        b, t = x.shape[:2]
        h = x.reshape(b, t, -1)
        keys = jax.random.split(key, len(self.layers))
        for layer, k in zip(self.layers, keys):
            h = layer(h, jax.random.normal(k, (b, self.hidden), h.dtype))
        last = h[jnp.arange(b), jnp.clip(lengths - 1, 0, t - 1)]
        features = jnp.tanh(self.to_features(last))
        return features, self.to_logits(features)
