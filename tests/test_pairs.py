"""Paired windows (the same content in another style) and the restyle losses that use them."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxstyle import data, losses
from jaxstyle.data import DataError, pairs
from jaxstyle.models import ModelConfig
from jaxstyle.training import state
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.terms import cross_partner, partner_in_square, same_style_partner, stylizer_loss
from tiny import tiny_config


@pytest.fixture(scope="module")
def synthetic(tiny_cache):
    config = tiny_config(tiny_cache)
    return data.load(data.DataSpec.from_config(config), config.cache_dir)


def test_content_key_drops_the_style():
    assert pairs.content_key("old_18_000.bvh") == "18_000.bvh"
    assert pairs.content_key("synthetic_old_walk_003.bvh") == "walk_003.bvh"
    with pytest.raises(DataError, match="nostyle.bvh"):
        pairs.content_key("nostyle.bvh")


def test_square_partners_are_the_three_other_cells():
    # Slots of a square: (s, a), (s, a'), (s', a), (s', a').
    assert np.asarray(partner_in_square(8)).tolist() == [2, 3, 0, 1, 6, 7, 4, 5]
    assert np.asarray(same_style_partner(8)).tolist() == [1, 0, 3, 2, 5, 4, 7, 6]
    assert np.asarray(cross_partner(8)).tolist() == [3, 2, 1, 0, 7, 6, 5, 4]


def test_dtw_recovers_a_known_time_warp():
    rng = np.random.default_rng(0)
    frames = 60
    t = np.linspace(0, 4 * np.pi, frames)
    base = np.zeros((frames, 21, 3), np.float32)
    base[:, :, 1] = 5.0 + rng.normal(scale=0.1, size=(1, 21))
    base[:, 0, 2] = np.cumsum(1.0 + 0.5 * np.sin(t))  # the root walks forward at a varying speed
    for joint in range(1, 21):
        base[:, joint, 0] = np.sin(t + joint) * (1 + 0.1 * joint)
        base[:, joint, 2] += base[:, 0, 2]
    warp = (frames - 1) * (np.linspace(0, 1, 80) ** 1.5)  # b is a slowed-then-hurried copy of a
    b = data.preprocess.interpolate_frames(base, warp)
    found = pairs.time_map(base, b)
    truth = np.interp(np.arange(frames), warp, np.arange(80))
    assert found.shape == (frames,) and np.all(np.diff(found) >= 0)
    assert np.abs(found - truth).mean() < 1.5, np.abs(found - truth).mean()
    assert np.abs(np.linspace(0, 79, frames) - truth).mean() > 4  # a linear map would be far off


def test_synthetic_targets_are_the_same_content_in_the_other_style(synthetic):
    ds = synthetic
    table = pairs.pair_table(ds)
    n, s = len(ds.windows), len(ds.styles)
    assert table.targets.shape == (n, s) + ds.windows.shape[1:] and table.valid.shape == (n, s)
    assert not table.valid[ds.val_indices].any()  # validation clips never serve as targets
    train = ds.train_indices
    assert table.valid[train].all()
    for w in train[::7]:
        for style in range(s):
            clip = ds.window_clip[w]
            match = [v for v in train if ds.clip_group[ds.window_clip[v]] == ds.clip_group[clip]
                     and ds.style[v] == style and ds.window_start[v] == ds.window_start[w]]
            assert len(match) == 1
            np.testing.assert_array_equal(table.targets[w, style], ds.windows[match[0]])


def test_batch_targets_follow_the_reference_style(synthetic):
    ds = synthetic
    table = pairs.pair_table(ds)
    idx = ds.train_indices[:4]
    ref = ds.train_indices[[-1, -2, -3, -4]]
    out = pairs.batch_targets(table, ds, idx, ref)
    styles = ds.style[ref]
    for i in range(4):
        np.testing.assert_allclose(out["target"][i], ds.normalize(table.targets[idx[i], styles[i]]), atol=1e-6)
    np.testing.assert_array_equal(out["target_valid"], table.valid[idx, styles])


def test_xia_pairs_are_aligned_training_clips(xia_dir, tmp_path):
    config = tiny_config(tmp_path)
    config.dataset, config.data_dir, config.data.fps, config.data.window = "xia", str(xia_dir), 30.0, 32
    ds = data.load(data.DataSpec.from_config(config), tmp_path)
    table = pairs.pair_table(ds)
    train, val = ds.train_indices, ds.val_indices
    assert not table.valid[val].any()
    own = table.targets[train, ds.style[train]]
    np.testing.assert_array_equal(own, ds.windows[train])  # a window's own style is itself
    # Every training window of a content whose other-style take is in training has that target.
    names = ds.clip_names
    walks = [(names.index(f"neutral_01_{take}.bvh"), names.index(f"{style}_01_{take}.bvh"), style)
             for take in ("000", "001") for style in ("old", "proud", "sexy", "angry")]
    a, b, style = next((a, b, s) for a, b, s in walks if not ds.clip_is_val[a] and not ds.clip_is_val[b])
    wa = np.flatnonzero(ds.window_clip == a)
    assert table.valid[wa, ds.styles.index(style)].all()
    # The alignment follows the gait: the warped old walk matches the neutral walk's phase
    # signals better than the same clip stretched linearly.
    warp = pairs.time_map(ds.clip(a), ds.clip(b))
    linear = np.linspace(0, len(ds.clip(b)) - 1, len(ds.clip(a)))
    signal = pairs.phase_signals(ds.clip(a))

    def error(frames):
        return np.abs(pairs.phase_signals(data.preprocess.interpolate_frames(ds.clip(b), frames)) - signal).mean()

    assert error(warp) < 0.8 * error(linear)


def test_pair_table_refuses_unpaired_data(synthetic):
    class Other:
        spec = type("Spec", (), {"dataset": "folder"})()
    with pytest.raises(DataError, match="loss.pair=0"):
        pairs.pair_table(Other())


def _batch(b=8, t=8, seed=0):
    rng = np.random.default_rng(seed)
    return {"motion": jnp.asarray(rng.normal(size=(b, t, 21, 3)), jnp.float32),
            "mask": jnp.ones((b, t), bool),
            "style": jnp.asarray([0, 0, 1, 1] * (b // 4), jnp.int32),
            "action": jnp.asarray([0, 1, 0, 1] * (b // 4), jnp.int32),
            "target": jnp.asarray(rng.normal(size=(b, t, 21, 3)), jnp.float32),
            "target_valid": jnp.asarray([True, False] * (b // 2))}


# Jitted: one program per network and loss weights (op by op, these tiny networks take several times longer).
_stylizer_loss = jax.jit(stylizer_loss, static_argnums=(0, 4))
_loss_grad = jax.jit(jax.grad(lambda params, graphdef, batch, cfg: stylizer_loss(graphdef, params, batch,
                                                                                 jax.random.key(0), cfg)[0]),
                     static_argnums=(1, 3))


@functools.partial(jax.jit, static_argnums=0)
def _restyled_and_cycled(graphdef, params, x, m):
    """Each window's code, the window restyled with its cross partner's code, and the code read from that."""
    from flax import nnx
    model = nnx.merge(graphdef, params)
    code = model.style_code(model.style_features(x, m), m)
    restyled = model.inject(model.content_features(x, m), code[cross_partner(x.shape[0])], m)
    return code, restyled, model.style_code(model.style_features(restyled, m), m)


def test_pair_term_is_the_restyled_window_against_its_valid_targets():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    graphdef, params = state.create("stylizer", cfg, 0)
    batch = _batch()
    loss_cfg = LossConfig(pair=1.0, style_cycle=1.0, velocity=0.0)
    total, terms = _stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    code, restyled, cycled = map(np.asarray, _restyled_and_cycled(graphdef, params, batch["motion"], batch["mask"]))
    valid = np.asarray(batch["target_valid"])
    expected = np.mean(np.square(restyled[valid] - np.asarray(batch["target"])[valid]))
    np.testing.assert_allclose(float(terms["pair"]), expected, rtol=1e-5)
    assert np.asarray(batch["style"])[np.asarray(partner_in_square(8))].tolist() == \
        np.asarray(batch["style"])[np.asarray(cross_partner(8))].tolist()
    np.testing.assert_allclose(float(terms["style_cycle"]),
                               np.mean(np.square(cycled - code[np.asarray(cross_partner(8))])), rtol=1e-5)
    # No valid target: the pair term is zero and so is its gradient.
    none = {**batch, "target_valid": jnp.zeros(8, bool)}
    grads = _loss_grad(params, graphdef, none, LossConfig(recon=0.0, style_con=0.0, content_con=0.0, pair=1.0))
    assert all(float(jnp.abs(g).max()) == 0.0 for g in jax.tree.leaves(grads))


def test_label_conditioned_stylizer_takes_its_code_from_the_style_label():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, style_source="label")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    from jaxstyle.models import style_code
    assert style_code.per_style(cfg) and model.style_code.table[...].shape == (8, 21, 16)
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    _, terms = _stylizer_loss(graphdef, params, batch, jax.random.key(0), LossConfig(pair=1.0, velocity=0.0))
    code = model.style_code.table[...][batch["style"]]
    expected = np.mean(np.square(np.asarray(model.inject(model.content_features(x, m), code, m)) - np.asarray(x)))
    np.testing.assert_allclose(float(terms["recon"]), expected, rtol=1e-5)
    with pytest.raises(ValueError, match="style_source"):
        ModelConfig(style_source="clip")


def test_output_residual_stylizer_starts_from_the_content():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, output_residual=True,
                      content_residual=True, injection="residual")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    cf = model.content_features(x, m)
    assert cf.shape == x.shape[:3] + (16 + 3,) and model.content_channels(cf).shape == x.shape[:3] + (16,)
    code = model.style_code(model.style_features(x, m), m)
    change = model.inject(cf, code, m) - x
    assert float(jnp.abs(change).mean()) > 1e-3  # the injector adds a learned change ...
    model.style_injector.out.kernel[...] = jnp.zeros_like(model.style_injector.out.kernel[...])
    model.style_injector.out.bias[...] = jnp.zeros_like(model.style_injector.out.bias[...])
    np.testing.assert_allclose(model.inject(cf, code[::-1], m), x, atol=1e-6)  # ... to the content itself
    _, terms = _stylizer_loss(graphdef, params, batch, jax.random.key(0), LossConfig(content_pre=1.0, pair=1.0))
    assert all(np.isfinite(float(v)) for v in terms.values())


def test_training_with_the_restyle_losses_logs_their_terms(tiny_cache, tmp_path):
    import json

    from jaxstyle.training import train
    config = tiny_config(tiny_cache, **{"loss.pair": 1.0, "loss.style_cycle": 1.0, "loss.style_swap": 1.0,
                                        "loss.file_units": 1.0, "model.output_residual": True,
                                        "model.injection": "residual", "train.generator": False})
    train(config, tmp_path / "run")
    records = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    logged = [r for r in records if "stylizer/pair" in r]
    assert logged and all(np.isfinite(r["stylizer/pair"]) and r["stylizer/pair"] > 0 for r in logged)
    assert all("stylizer/style_cycle" in r for r in logged)
    assert all(np.isfinite(r["stylizer/style_swap"]) and r["stylizer/style_swap"] > 0 for r in logged)
    # the run loads back and restyles
    from jaxstyle import inference
    run = inference.load_run(tmp_path / "run")
    x = np.random.default_rng(0).normal(size=(2, run.window) + run.mean.shape).astype(np.float32)
    y = run.inject(x, run.style_code(x[::-1]))
    assert y.shape == x.shape and np.isfinite(y).all()
    assert run.style_code(x).shape == (2,) + run.mean.shape[:1] + (int(config.model.dim),)


def test_prototype_code_is_the_style_table_mixed_by_the_classifiers_probabilities():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=3, style_pool="prototype")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    style = batch["style"] % 3
    batch = {**batch, "style": style}
    sf = model.style_features(x, m)
    logits = model.style_code.logits(sf, m)
    assert logits.shape == (8, 3)
    weights = np.asarray(jax.nn.softmax(logits, axis=-1))
    table = np.asarray(model.style_code.table[...])
    np.testing.assert_allclose(model.style_code(sf, m), np.einsum("bs,sjd->bjd", weights, table), rtol=1e-5, atol=1e-6)
    # loss.style_class is the classifier's cross-entropy against the windows' style labels
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, style_class=2.0)
    total, terms = _stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    expected = -np.mean(np.log(weights)[np.arange(8), np.asarray(style)])
    np.testing.assert_allclose(float(terms["style_class"]), expected, rtol=1e-5)
    np.testing.assert_allclose(float(total), 2.0 * expected, rtol=1e-5)
    grads = _loss_grad(params, graphdef, batch, loss_cfg)
    assert float(jnp.abs(grads["style_code"]["classifier"]["kernel"][...]).max()) > 0
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grads["style_extractor"])) > 0
    # the code lies in the span of the table whatever the reference: a table of zeros gives zeros
    zeroed = nnx.merge(graphdef, params, copy=True)
    zeroed.style_code.table[...] = jnp.zeros_like(zeroed.style_code.table[...])
    assert float(jnp.abs(zeroed.style_code(sf, m)).max()) == 0.0


def test_teacher_code_trains_with_the_labels_table_row_and_leaves_the_classifier_to_style_class():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=3, style_pool="prototype")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    batch = _batch()
    batch = {**batch, "style": batch["style"] % 3}
    x, m = batch["motion"], batch["mask"]
    cf = model.content_features(x, m)
    for share in (1.0, 0.25):
        loss_cfg = LossConfig(style_con=0.0, content_con=0.0, velocity=0.0, teacher_code=share)
        _, terms = _stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
        code = share * model.style_code.rows(batch["style"]) + (1 - share) * model.style_code(model.style_features(x, m), m)
        expected = losses.reconstruction(model.inject(cf, code, m), x, m)
        np.testing.assert_allclose(float(terms["recon"]), float(expected), rtol=1e-5)
    # at 1 the reconstruction does not reach the classifier: only loss.style_class trains it
    loss_cfg = LossConfig(style_con=0.0, content_con=0.0, teacher_code=1.0)
    grads = _loss_grad(params, graphdef, batch, loss_cfg)
    assert float(jnp.abs(grads["style_code"]["classifier"]["kernel"][...]).max()) == 0.0
    assert float(jnp.abs(grads["style_code"]["table"][...]).max()) > 0


@pytest.mark.parametrize("term", ["style_class", "teacher_code"])
def test_prototype_terms_need_the_prototype_code(tiny_cache, term):
    config = tiny_config(tiny_cache, **{f"loss.{term}": 1.0})
    with pytest.raises(ValueError, match=f"loss.{term} acts on the style code of model.style_pool='prototype'"):
        ModelConfig.from_config(config)
    config = tiny_config(tiny_cache, **{"model.style_pool": "prototype", "loss.teacher_code": 1.5})
    with pytest.raises(ValueError, match="loss.teacher_code is a share of the label's code, from 0 to 1; got 1.5"):
        ModelConfig.from_config(config)
