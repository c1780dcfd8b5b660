"""Losses against naive implementations; masking."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstyle import losses


def _naive_supcon(f, y, tau):
    z = f / np.linalg.norm(f, axis=1, keepdims=True)
    b = len(y)
    total, count = 0.0, 0
    for i in range(b):
        pos = [p for p in range(b) if p != i and y[p] == y[i]]
        if not pos:
            continue
        others = [a for a in range(b) if a != i]
        denom = np.log(sum(np.exp(z[i] @ z[a] / tau) for a in others))
        total += -np.mean([z[i] @ z[p] / tau - denom for p in pos])
        count += 1
    return total / count


@pytest.mark.parametrize("tau", [0.8, 0.1])
def test_supervised_contrastive_matches_naive_loops(tau):
    rng = np.random.default_rng(0)
    f = rng.normal(size=(12, 5))
    y = np.array([0, 0, 1, 1, 1, 2, 2, 3, 0, 1, 2, 4])  # label 3 and 4 have no positives
    got = float(losses.supervised_contrastive(jnp.asarray(f), jnp.asarray(y), tau))
    np.testing.assert_allclose(got, _naive_supcon(f, y, tau), rtol=1e-5)


def test_supervised_contrastive_is_scale_invariant_and_prefers_clusters():
    rng = np.random.default_rng(1)
    y = np.repeat(np.arange(4), 5)
    f = rng.normal(size=(20, 8))
    a = losses.supervised_contrastive(jnp.asarray(f), jnp.asarray(y), 0.5)
    b = losses.supervised_contrastive(jnp.asarray(7.0 * f), jnp.asarray(y), 0.5)
    np.testing.assert_allclose(a, b, rtol=1e-5)
    centres = rng.normal(size=(4, 8)) * 5
    clustered = centres[y] + 0.1 * rng.normal(size=(20, 8))
    assert float(losses.supervised_contrastive(jnp.asarray(clustered), jnp.asarray(y), 0.5)) < float(a)


def test_supervised_contrastive_valid_mask_and_gradient():
    rng = np.random.default_rng(2)
    f = jnp.asarray(rng.normal(size=(8, 4)), jnp.float32)
    y = jnp.asarray([0, 0, 1, 1, 2, 2, 3, 3])
    valid = jnp.asarray([1, 1, 1, 1, 1, 1, 0, 0], bool)
    full = losses.supervised_contrastive(f[:6], y[:6], 0.8)
    masked = losses.supervised_contrastive(f, y, 0.8, valid)
    np.testing.assert_allclose(masked, full, rtol=1e-5)
    g = jax.grad(lambda f: losses.supervised_contrastive(f, y, 0.8))(f)
    assert np.all(np.isfinite(np.asarray(g)))


def test_masked_mse_ignores_padded_frames():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(2, 6, 3, 3))
    b = rng.normal(size=(2, 6, 3, 3))
    mask = np.array([[1, 1, 1, 0, 0, 0], [1, 1, 1, 1, 1, 1]], bool)
    want = np.concatenate([((a - b) ** 2)[0, :3].ravel(), ((a - b) ** 2)[1].ravel()]).mean()
    np.testing.assert_allclose(losses.masked_mse(jnp.asarray(a), jnp.asarray(b), jnp.asarray(mask)), want,
                               rtol=1e-5)
    b2 = b.copy()
    b2[0, 3:] = 1e6
    np.testing.assert_allclose(losses.masked_mse(jnp.asarray(a), jnp.asarray(b2), jnp.asarray(mask)), want,
                               rtol=1e-5)


def test_reconstruction_velocity_term():
    x = jnp.zeros((1, 4, 2, 3))
    y = x.at[:, 2].set(1.0)
    mask = jnp.ones((1, 4), bool)
    plain = losses.reconstruction(y, x, mask)
    with_velocity = losses.reconstruction(y, x, mask, velocity_weight=1.0)
    np.testing.assert_allclose(plain, 0.25, rtol=1e-6)
    np.testing.assert_allclose(with_velocity - plain, 2 / 3, rtol=1e-5)


def test_kl_divergence():
    np.testing.assert_allclose(losses.kl_divergence(jnp.zeros((3, 4)), jnp.zeros((3, 4))), 0.0, atol=1e-7)
    mean = jnp.ones((2, 4))
    np.testing.assert_allclose(losses.kl_divergence(mean, jnp.zeros((2, 4))), 2.0, rtol=1e-6)


def test_reconstruction_in_file_units_weighs_each_coordinate_by_its_std():
    from jaxstyle.config import base_config
    from jaxstyle.training.losses_config import LossConfig

    std = np.ones((2, 3), np.float32)
    std[0] = 10.0  # the root's trajectory spreads ten times more than the other joint
    config = base_config()
    assert LossConfig.from_config(config, std).position_scale(2) is None  # off by default
    config.loss.file_units = 1.0
    cfg = LossConfig.from_config(config, std)
    scale = cfg.position_scale(2)
    np.testing.assert_allclose(scale[0] / scale[1], 10.0, rtol=1e-6)
    np.testing.assert_allclose(np.mean(scale ** 2), 1.0, rtol=1e-6)  # same overall size as plain units
    x = jnp.zeros((1, 4, 2, 3))
    mask = jnp.ones((1, 4), bool)
    root_off, joint_off = x.at[:, :, 0].set(0.1), x.at[:, :, 1].set(0.1)
    plain = [float(losses.reconstruction(y, x, mask)) for y in (root_off, joint_off)]
    weighted = [float(losses.reconstruction(y, x, mask, scale=jnp.asarray(scale))) for y in (root_off, joint_off)]
    np.testing.assert_allclose(plain[0], plain[1], rtol=1e-6)
    np.testing.assert_allclose(weighted[0] / weighted[1], 100.0, rtol=1e-4)
    with pytest.raises(ValueError, match="standard deviations"):
        LossConfig.from_config(config).position_scale(2)
