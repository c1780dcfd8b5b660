"""The blocks: instance norm and AdaIN as masked reductions, masked attention, SA/TA/SAIN/TAIN/SADA/TADA."""

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from flax import nnx

from jaxstyle import nn
from jaxstyle.nn.layers import JOINTS, TIME

B, T, J, D = 3, 8, 5, 16


def _x(seed=0, shape=(B, T, J, D)):
    return jnp.asarray(np.random.default_rng(seed).normal(size=shape) * 3 + 1, jnp.float32)


def _mask(lengths=(8, 5, 3)):
    return jnp.arange(T)[None, :] < jnp.asarray(lengths)[:, None]


def test_instance_norm_over_time_uses_only_valid_frames():
    x, m = _x(), _mask()
    y = nn.instance_norm(x, TIME, m)
    chex.assert_shape(y, (B, T, J, D))
    for b, n in enumerate((8, 5, 3)):
        valid = np.asarray(y[b, :n])
        np.testing.assert_allclose(valid.mean(0), 0, atol=1e-5)
        np.testing.assert_allclose(valid.std(0), 1, atol=1e-2)
    # Changing padded frames changes nothing on valid frames.
    x2 = x.at[2, 3:].set(1e3)
    y2 = nn.instance_norm(x2, TIME, m)
    np.testing.assert_allclose(y2[2, :3], y[2, :3], atol=1e-5)


def test_instance_norm_over_joints():
    y = nn.instance_norm(_x(), JOINTS)
    np.testing.assert_allclose(np.asarray(y).mean(2), 0, atol=1e-5)
    np.testing.assert_allclose(np.asarray(y).std(2), 1, atol=1e-2)


def test_adain_sets_the_statistics():
    x, m = _x(), _mask()
    gamma = jnp.full((B, 1, J, D), 2.5)
    beta = jnp.full((B, 1, J, D), -1.0)
    y = np.asarray(nn.adain(x, gamma, beta, TIME, m))
    np.testing.assert_allclose(y[0].mean(0), -1.0, atol=1e-4)
    np.testing.assert_allclose(y[0].std(0), 2.5, atol=2e-2)


def _naive_attention(attn, x, key_mask):
    """Single-sequence reference: x [S, D] with the module's own weights."""
    w_qkv = np.asarray(attn.qkv.kernel[...])
    b_qkv = np.asarray(attn.qkv.bias[...])
    w_o, b_o = np.asarray(attn.out.kernel[...]), np.asarray(attn.out.bias[...])
    s, d = x.shape
    h = attn.heads
    qkv = x @ w_qkv + b_qkv
    q, k, v = qkv[:, :d], qkv[:, d:2 * d], qkv[:, 2 * d:]
    out = np.zeros((s, d))
    c = d // h
    for head in range(h):
        sl = slice(head * c, (head + 1) * c)
        logits = q[:, sl] @ k[:, sl].T / np.sqrt(c)
        logits[:, ~key_mask] = -np.inf
        w = np.exp(logits - logits.max(1, keepdims=True))
        w /= w.sum(1, keepdims=True)
        out[:, sl] = w @ v[:, sl]
    return out @ w_o + b_o


def test_multi_head_attention_matches_a_naive_implementation_with_a_key_mask():
    attn = nn.MultiHeadAttention(D, 4, rngs=nnx.Rngs(0))
    x = np.random.default_rng(1).normal(size=(2, 7, D)).astype(np.float32)
    mask = np.array([[1, 1, 1, 1, 0, 0, 1], [1, 1, 1, 1, 1, 1, 1]], bool)
    got = np.asarray(attn(jnp.asarray(x), jnp.asarray(mask)))
    for b in range(2):
        np.testing.assert_allclose(got[b], _naive_attention(attn, x[b], mask[b]), atol=1e-4)


def test_heads_must_divide_dim():
    with pytest.raises(ValueError, match="multiple of model.heads"):
        nn.MultiHeadAttention(10, 4, rngs=nnx.Rngs(0))


@pytest.mark.parametrize("name", ["SA", "TA", "SAIN", "TAIN", "SADA", "TADA"])
def test_every_block_keeps_shape_and_ignores_padded_frames(name):
    rngs = nnx.Rngs(0)
    cls = getattr(nn, name)
    if name in ("TA", "TAIN", "TADA"):
        block = cls(D, 4, 2, T, rngs=rngs)
    else:
        block = cls(D, 4, 2, rngs=rngs)
    x, m = _x(), _mask()
    style = _x(7, (B, J, D))
    call = (lambda x: block(x, style, m)) if name in ("SADA", "TADA") else (lambda x: block(x, m))
    y = call(x)
    chex.assert_shape(y, (B, T, J, D))
    chex.assert_tree_all_finite(y)
    y2 = call(x.at[1, 5:].set(100.0).at[2, 3:].set(-50.0))
    np.testing.assert_allclose(y2[1, :5], y[1, :5], atol=1e-4)
    np.testing.assert_allclose(y2[2, :3], y[2, :3], atol=1e-4)


@pytest.mark.parametrize("name", ["SADA", "TADA"])
def test_style_injection_depends_on_the_style_code(name):
    rngs = nnx.Rngs(0)
    block = nn.TADA(D, 4, 2, T, rngs=rngs) if name == "TADA" else nn.SADA(D, 4, 2, rngs=rngs)
    x, m = _x(), _mask()
    a = block(x, _x(1, (B, J, D)), m)
    b = block(x, _x(2, (B, J, D)), m)
    assert float(jnp.abs(a - b).mean()) > 1e-3


def test_sain_and_tain_remove_per_sample_offsets():
    """Instance normalisation makes the output blind to a per-sample, per-channel offset and scale."""
    rngs = nnx.Rngs(0)
    x, m = _x(), _mask()
    offset = _x(3, (B, 1, 1, D))
    # SAIN normalises first, so scale and offset vanish; TAIN adds its temporal embedding
    # before normalising, so only an offset (constant over time) vanishes.
    for block, scale in ((nn.SAIN(D, 4, 2, rngs=rngs), 2.0), (nn.TAIN(D, 4, 2, T, rngs=rngs), 1.0)):
        y1 = block(x, m)
        y2 = block(scale * x + offset, m)
        for b, n in enumerate((8, 5, 3)):
            np.testing.assert_allclose(y2[b, :n], y1[b, :n], atol=2e-3)


def test_residual_sain_and_tain_carry_per_sample_offsets_through_the_stream():
    """With residual=True the normalisation only feeds attention and MLP: an offset passes straight through."""
    rngs = nnx.Rngs(0)
    x, m = _x(), _mask()
    offset = _x(3, (B, 1, 1, D))
    for block in (nn.SAIN(D, 4, 2, residual=True, rngs=rngs), nn.TAIN(D, 4, 2, T, residual=True, rngs=rngs)):
        y1 = block(x, m)
        y2 = block(x + offset, m)
        for b, n in enumerate((8, 5, 3)):
            np.testing.assert_allclose(y2[b, :n], y1[b, :n] + offset[b, 0], atol=2e-3)
        assert float(jnp.abs(block(2.0 * x, m) - 2.0 * y1).max()) > 1e-2  # not a linear map


def test_temporal_embedding_rejects_long_clips():
    emb = nn.TemporalEmbedding(4, D, rngs=nnx.Rngs(0))
    with pytest.raises(ValueError, match="longer than the model's window of 4"):
        emb(_x())


@pytest.mark.parametrize("axis", [TIME, JOINTS])
def test_residual_dynamic_adain_edits_the_content_statistics_instead_of_replacing_them(axis):
    """The paper's AdaIN forgets the content's mean along the axis; the residual form keeps it."""
    x, m = _x(), _mask()
    style = _x(5, (B, J, D))
    offset = _x(6, (B, 1, 1, D)) if axis == TIME else _x(6, (B, T, 1, D))
    paper = nn.DynamicAdaIN(D, axis, rngs=nnx.Rngs(0))
    residual = nn.DynamicAdaIN(D, axis, residual=True, rngs=nnx.Rngs(0))
    valid = [(b, n) for b, n in enumerate((8, 5, 3))]
    # A content offset constant along the axis: gone from the paper's output, kept by the residual one.
    for b, n in valid:
        np.testing.assert_allclose(paper(x + offset, style, m)[b, :n], paper(x, style, m)[b, :n], atol=2e-3)
        np.testing.assert_allclose(residual(x + offset, style, m)[b, :n],
                                   residual(x, style, m)[b, :n] + offset[b, 0 if axis == TIME else slice(0, n)],
                                   atol=2e-3)
    # The residual form is x + gate * (gamma * (x - mean) + beta).
    gamma, beta = jnp.split(residual.to_gamma_beta(style)[:, None], 2, axis=-1)
    gate = jax.nn.sigmoid(residual.gate_content(nn.instance_norm(x, axis, m)) + residual.gate_style(style)[:, None])
    mean, _ = nn.instance_norm_moments(x, axis, m)
    np.testing.assert_allclose(residual(x, style, m), x + gate * (jnp.tanh(gamma) * (x - mean) + beta), rtol=1e-5, atol=1e-5)


def test_low_pass_is_a_gaussian_over_the_valid_frames_renormalised_at_the_edges():
    from scipy.ndimage import gaussian_filter1d

    from jaxstyle.nn.layers import low_pass

    x = np.asarray(_x(4, (3, 20, 2, 3)), np.float64)
    lengths = (20, 13, 2)
    mask = np.arange(20)[None] < np.asarray(lengths)[:, None]
    for sigma in (1.5, 1.1, 0.4):
        y = np.asarray(low_pass(jnp.asarray(x, jnp.float32), jnp.asarray(mask), sigma))
        for b, n in enumerate(lengths):
            # scipy's filter with zeros beyond the valid frames, divided by the weight that falls inside them
            smooth = gaussian_filter1d(x[b, :n], sigma, axis=0, mode="constant", truncate=3.0)
            inside = gaussian_filter1d(np.ones(n), sigma, mode="constant", truncate=3.0)
            np.testing.assert_allclose(y[b, :n], smooth / inside[:, None, None], atol=1e-5)
        np.testing.assert_array_equal(y[~mask], np.asarray(x, np.float32)[~mask])  # padding kept as it was
    # An affine map (the standardisation) commutes with it; a constant motion stays put; 0 is off.
    scale, shift = 0.3, 2.0
    moved = np.asarray(low_pass(jnp.asarray(x * scale + shift, jnp.float32), jnp.asarray(mask), sigma))
    np.testing.assert_allclose(moved, y * scale + shift, atol=1e-5)
    still = np.full((1, 20, 2, 3), 7.0, np.float32)
    np.testing.assert_allclose(np.asarray(low_pass(jnp.asarray(still), None, 2.0)), still, rtol=1e-6)
    np.testing.assert_array_equal(np.asarray(low_pass(jnp.asarray(x, jnp.float32), jnp.asarray(mask), 0.0)),
                                  np.asarray(x, np.float32))
    assert low_pass(jnp.asarray(still, jnp.bfloat16), None, 1.5).dtype == jnp.bfloat16
