"""The networks: shapes, masking, the SA-only / TA-only variants, generator sampling."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from jaxstyle.models import ModelConfig, MotionGenerator, Stylizer
from jaxstyle.models.motion_generator import fit_prior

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
    with pytest.raises(ValueError, match="model.latent_prior must be one of normal, fitted, got 'gmm'"):
        ModelConfig(latent_prior="gmm")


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


def test_the_papers_generator_samples_z_from_the_standard_normal_and_holds_no_prior():
    model = MotionGenerator(CFG, rngs=nnx.Rngs(0))
    assert not hasattr(model, "prior_mean") and not hasattr(model, "prior_scale")
    action, key = jnp.asarray([0, 1, 2]), jax.random.key(3)
    z = jax.random.normal(key, (3, CFG.latent_dim))
    np.testing.assert_array_equal(model.sample(action, key), model.decode(z, action))


def test_sample_sigma_low_passes_the_sampled_motions_only():
    from jaxstyle.nn.layers import low_pass

    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, sample_sigma=1.5)
    smooth, plain = MotionGenerator(cfg, rngs=nnx.Rngs(0)), MotionGenerator(CFG, rngs=nnx.Rngs(0))
    action, key, m = jnp.asarray([0, 1, 2, 3]), jax.random.key(5), _mask()
    raw = plain.sample(action, key, mask=m)
    np.testing.assert_allclose(smooth.sample(action, key, mask=m), low_pass(raw, m, 1.5), atol=1e-6)
    assert float(jnp.abs(smooth.sample(action, key, mask=m) - raw).max()) > 1e-3
    # Training's reconstruction is not filtered.
    x = _motion(0)
    np.testing.assert_array_equal(smooth(x, m, action, key)[0], plain(x, m, action, key)[0])
    with pytest.raises(ValueError, match="sample_sigma"):
        ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, sample_sigma=-1.0)


def test_fitted_prior_draws_z_from_each_actions_gaussian():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, latent_prior="fitted")
    model = MotionGenerator(cfg, rngs=nnx.Rngs(0))
    action, key = jnp.asarray([0, 1, 1]), jax.random.key(3)
    eps = jax.random.normal(key, (3, cfg.latent_dim))
    # Before any fit, the prior is N(0, I): the paper's draw.
    np.testing.assert_allclose(model.sample(action, key), model.decode(eps, action), atol=1e-6)
    rng = np.random.default_rng(0)
    mean = rng.normal(size=(cfg.num_actions, cfg.latent_dim)).astype(np.float32)
    scale = np.tril(rng.normal(size=(cfg.num_actions, cfg.latent_dim, cfg.latent_dim))).astype(np.float32)
    model.prior_mean[...], model.prior_scale[...] = mean, scale
    z = mean[np.asarray(action)] + np.einsum("bij,bj->bi", scale[np.asarray(action)], np.asarray(eps))
    np.testing.assert_allclose(model.sample(action, key), model.decode(jnp.asarray(z), action), atol=1e-5)


def test_fit_prior_matches_the_moments_of_each_actions_posteriors():
    rng = np.random.default_rng(0)
    mean, log_var = rng.normal(size=(7, 3)), rng.normal(size=(7, 3)) * 0.3
    actions = np.asarray([0, 0, 0, 2, 2, 2, 2])
    prior_mean, prior_scale = fit_prior(mean, log_var, actions, num_actions=4)
    assert prior_mean.shape == (4, 3) and prior_scale.shape == (4, 3, 3)
    for a, rows in ((0, [0, 1, 2]), (2, [3, 4, 5, 6])):
        np.testing.assert_allclose(prior_mean[a], mean[rows].mean(0), atol=1e-6)
        spread = mean[rows] - mean[rows].mean(0)
        cov = spread.T @ spread / len(rows) + np.diag(np.exp(log_var[rows]).mean(0))
        np.testing.assert_allclose(prior_scale[a] @ prior_scale[a].T, cov, atol=1e-5)
        np.testing.assert_array_equal(np.triu(prior_scale[a], 1), 0)
    # Actions without windows keep N(0, I).
    for a in (1, 3):
        np.testing.assert_array_equal(prior_mean[a], 0)
        np.testing.assert_array_equal(prior_scale[a], np.eye(3))
    # One window: its own posterior.
    m1, s1 = fit_prior(mean[:1], log_var[:1], np.asarray([1]), num_actions=2)
    np.testing.assert_allclose(m1[1], mean[0], atol=1e-6)
    np.testing.assert_allclose(s1[1], np.diag(np.exp(0.5 * log_var[0])), atol=1e-6)


def test_path_transform_turns_and_stretches_the_roots_path_about_its_first_frame():
    from jaxstyle.models.style_injector import PathMap
    base = _motion(3, b=2)
    # A quarter turn (x, z) -> (z, -x) for window 0, a doubling for window 1, as changes of the identity.
    change = jnp.asarray([[-1.0, 1.0, -1.0, -1.0], [1.0, 0.0, 0.0, 1.0]])
    out = PathMap.mapped_path(base, change)
    start = base[:, :1, 0, ::2]
    rel = base[:, :, 0, ::2] - start
    np.testing.assert_allclose(out[0, :, 0, ::2] - start[0], jnp.stack([rel[0, :, 1], -rel[0, :, 0]], -1), atol=1e-6)
    np.testing.assert_allclose(out[1, :, 0, ::2] - start[1], 2.0 * rel[1], atol=1e-6)
    np.testing.assert_array_equal(out[:, 0], base[:, 0])          # the first frame stays where it is
    np.testing.assert_array_equal(out[..., 0, 1], base[..., 0, 1])  # the root's height is not mapped
    np.testing.assert_array_equal(out[:, :, 1:], base[:, :, 1:])    # nor are the other joints


def test_path_transform_starts_as_the_plain_residual_stylizer_and_learns_its_map():
    plain = ModelConfig(frames=8, dim=16, depth=1, heads=2, output_residual=True)
    mapped = ModelConfig(frames=8, dim=16, depth=1, heads=2, output_residual=True, path_transform=True)
    a, b = Stylizer(plain, rngs=nnx.Rngs(0)), Stylizer(mapped, rngs=nnx.Rngs(0))
    content, style, m = _motion(0), _motion(1), _mask()
    run = nnx.jit(lambda model: model(content, m, style, m))  # one program each (op by op is several times slower)
    np.testing.assert_allclose(run(b), run(a), atol=1e-6)
    graphdef, params = nnx.split(b, nnx.Param)

    def travel(p):  # the mean root x/z of the result, which only the path map and the output layer move
        return nnx.merge(graphdef, p)(content, m, style, m)[:, :, 0, ::2].sum()

    grad = jax.jit(jax.grad(travel))(params)
    assert float(jnp.abs(grad["style_injector"]["path"]["linear"]["kernel"][...]).sum()) > 0
    with pytest.raises(ValueError, match="model.path_transform maps the content's root path"):
        ModelConfig(path_transform=True)
