"""The one helper for calling a network on many windows: fixed-size padded batches, one compilation per shape."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstyle import batching
from jaxstyle.models import ModelConfig
from jaxstyle.training import feature_eval, state


def _scaled(model, x, m):
    return x * 2.0 + m[..., None], jnp.sum(x, axis=-1)


def test_over_batches_pads_the_last_batch_and_compiles_once():
    call = jax.jit(lambda x, m: _scaled(None, x, m))
    x = np.arange(23 * 3, dtype=np.float32).reshape(23, 3)
    m = np.arange(23, dtype=np.float32)
    for rows in (23, 5, 16):
        a, b = batching.over_batches(call, x[:rows], m[:rows], size=8)
        np.testing.assert_array_equal(a, x[:rows] * 2.0 + m[:rows, None])
        np.testing.assert_array_equal(b, x[:rows].sum(-1))
    assert call._cache_size() == 1  # 23 = 8 + 8 + 7 (padded), 5 (padded) and 16 rows: one shape


def test_over_batches_gives_each_batch_its_own_key():
    keys = batching.over_batches(lambda x, k: jnp.broadcast_to(jax.random.key_data(k), (len(x), 2)),
                                 np.zeros(10), size=4, key=jax.random.key(7))
    for number, start in enumerate(range(0, 10, 4)):
        expected = np.asarray(jax.random.key_data(jax.random.fold_in(jax.random.key(7), number)))
        np.testing.assert_array_equal(keys[start], expected)


def test_over_batches_rejects_empty_input_and_bad_sizes():
    with pytest.raises(ValueError, match="at least one row"):
        batching.over_batches(lambda x: x, np.zeros((0, 2)))
    with pytest.raises(ValueError, match="must be positive"):
        batching.over_batches(lambda x: x, np.zeros((3, 2)), size=0)


def test_even_size_splits_into_the_fewest_near_equal_batches():
    assert batching.even_size(267, 256) == 136      # 2 batches of 136 (5 rows of padding), not 256 + 11
    assert batching.even_size(100, 256) == 104
    assert batching.even_size(512, 256) == 256
    assert batching.even_size(3, 256) == 8
    assert batching.even_size(10, 4) == 4


def test_bucket_size_is_a_power_of_two_up_to_the_batch_then_even_batches():
    assert [batching.bucket_size(n, 256) for n in (1, 8, 9, 50, 64, 65, 256)] == [8, 8, 16, 64, 64, 128, 256]
    assert batching.bucket_size(400, 256) == 224   # 2 x 224 rows for 400, not 2 x 256
    assert batching.bucket_size(1000, 256) == 256


def test_over_batches_without_a_size_uses_the_bucket():
    seen = []
    call = lambda x: (seen.append(len(x)), x * 3)[1]  # noqa: E731
    out = batching.over_batches(call, np.arange(50.0))
    np.testing.assert_array_equal(out, np.arange(50.0) * 3)
    assert seen == [64]


def test_model_call_is_shared_and_stylizer_features_match_a_direct_call():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    graphdef, params = state.create("stylizer", cfg, 0)
    assert batching.model_call(graphdef, _scaled) is batching.model_call(graphdef, _scaled)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(11, 8, 21, 3)).astype(np.float32)
    m = np.arange(8)[None] < rng.integers(3, 9, size=11)[:, None]
    sf, cf = feature_eval.stylizer_features(graphdef, params, x, m, batch=4)
    model = state.merge(graphdef, params)
    direct_sf = model.pooled(model.style_features(x, m), m)
    np.testing.assert_allclose(sf, direct_sf / np.linalg.norm(direct_sf, axis=-1, keepdims=True), atol=1e-5)
    assert sf.shape == cf.shape == (11, 16)
