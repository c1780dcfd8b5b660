"""The networks: shapes, masking, the SA-only / TA-only variants, generator sampling."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from jaxstyle.models import ModelConfig, MotionGenerator, Stylizer

CFG = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)


def _motion(seed, b=4, t=8):
    return jnp.asarray(np.random.default_rng(seed).normal(size=(b, t, 21, 3)), jnp.float32)


def _mask(b=4, t=8):
    return jnp.arange(t)[None] < jnp.asarray([8, 6, 4, 8][:b])[:, None]


def test_stylizer_shapes_and_masking():
    model = Stylizer(CFG, rngs=nnx.Rngs(0))
    content, style, m = _motion(0), _motion(1), _mask()
    y = model(content, m, style, m)
    chex.assert_shape(y, (4, 8, 21, 3))
    chex.assert_tree_all_finite(y)
    # Padded frames of content or reference do not change the valid output.
    y2 = model(content.at[2, 4:].set(9.0), m, style.at[1, 6:].set(-9.0), m)
    np.testing.assert_allclose(y2[2, :4], y[2, :4], atol=1e-4)
    np.testing.assert_allclose(y2[1, :6], y[1, :6], atol=1e-4)
    # The style reference matters.
    y3 = model(content, m, _motion(2), m)
    assert float(jnp.abs(y3 - y).mean()) > 1e-4
    sf = model.style_features(style, m)
    chex.assert_shape(model.style_code(sf, m), (4, 21, 16))
    chex.assert_shape(model.style_embedding(sf, m), (4, 16))


def test_reference_may_have_another_length():
    model = Stylizer(CFG, rngs=nnx.Rngs(0))
    y = model(_motion(0), None, _motion(1, t=5), None)
    chex.assert_shape(y, (4, 8, 21, 3))


@pytest.mark.parametrize("blocks,kinds", [("both", {"SA", "TA"}), ("spatial", {"SA"}), ("temporal", {"TA"})])
def test_block_sets(blocks, kinds):
    cfg = ModelConfig(frames=8, dim=16, depth=2, heads=2, blocks=blocks)
    model = Stylizer(cfg, rngs=nnx.Rngs(0))
    names = {type(b).__name__ for b in model.style_extractor.blocks}
    assert names == kinds
    content = {"SA": "SAIN", "TA": "TAIN"}
    assert {type(b).__name__ for b in model.content_extractor.blocks} == {content[k] for k in kinds}
    inject = {"SA": "SADA", "TA": "TADA"}
    assert {type(b).__name__ for b in model.style_injector.blocks} == {inject[k] for k in kinds}
    chex.assert_shape(model(_motion(0), None, _motion(1), None), (4, 8, 21, 3))


def test_bad_model_config():
    with pytest.raises(ValueError, match="model.blocks must be one of"):
        ModelConfig(blocks="both_ways")
    with pytest.raises(ValueError, match="multiple of model.heads"):
        ModelConfig(dim=30, heads=4)


def test_generator_reconstructs_and_samples_diverse_motions():
    model = MotionGenerator(CFG, rngs=nnx.Rngs(0))
    x, m = _motion(0), _mask()
    action = jnp.asarray([0, 1, 2, 3])
    recon, mean, log_var = model(x, m, action, jax.random.key(0))
    chex.assert_shape(recon, (4, 8, 21, 3))
    chex.assert_shape((mean, log_var), (4, 8))
    a = model.sample(action, jax.random.key(1))
    b = model.sample(action, jax.random.key(2))
    chex.assert_shape(a, (4, 8, 21, 3))
    assert float(jnp.abs(a - b).mean()) > 1e-4
    np.testing.assert_array_equal(a, model.sample(action, jax.random.key(1)))
    # The action label matters.
    c = model.decode(jnp.zeros((2, 8)), jnp.asarray([0, 4]))
    assert float(jnp.abs(c[0] - c[1]).mean()) > 1e-4
