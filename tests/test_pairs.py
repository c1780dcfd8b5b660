"""Paired windows (the same content in another style) and the restyle losses that use them."""

import jax
import jax.numpy as jnp
import numpy as np
import optax
import pytest

from jaxstyle import data, losses
from jaxstyle.data import DataError, augment, pairs
from jaxstyle.models import ModelConfig
from jaxstyle.training import state
from jaxstyle.training.losses_config import LossConfig
from jaxstyle.training.steps import cross_partner, partner_in_square, same_style_partner, stylizer_loss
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


def test_batch_targets_follow_the_reference_style_and_the_mirror(synthetic):
    ds = synthetic
    table = pairs.pair_table(ds)
    idx = ds.train_indices[:4]
    ref = ds.train_indices[[-1, -2, -3, -4]]
    flip = np.array([False, True, False, True])
    out = pairs.batch_targets(table, ds, idx, ref, flip)
    styles = ds.style[ref]
    np.testing.assert_allclose(out["target"][0], ds.normalize(table.targets[idx[0], styles[0]]), atol=1e-6)
    np.testing.assert_allclose(out["target"][1], ds.normalize(augment.mirror(table.targets[idx[1], styles[1]])),
                               atol=1e-6)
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


def test_pair_term_is_the_restyled_window_against_its_valid_targets():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8)
    graphdef, params = state.create("stylizer", cfg, 0)
    batch = _batch()
    loss_cfg = LossConfig(pair=1.0, style_cycle=1.0, style_consistency=1.0, velocity=0.0)
    total, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    x, m = batch["motion"], batch["mask"]
    code = model.style_code(model.style_features(x, m), m)
    restyled = model.inject(model.content_features(x, m), code[np.asarray(cross_partner(8))], m)
    valid = np.asarray(batch["target_valid"])
    expected = np.mean(np.square(np.asarray(restyled)[valid] - np.asarray(batch["target"])[valid]))
    np.testing.assert_allclose(float(terms["pair"]), expected, rtol=1e-5)
    # the same content restyled with the code of the reference's style and the content's action
    other = model.inject(model.content_features(x, m), code[np.asarray(partner_in_square(8))], m)
    np.testing.assert_allclose(float(terms["style_consistency"]), np.mean(np.square(np.asarray(restyled - other))),
                               rtol=1e-5)
    assert np.asarray(batch["style"])[np.asarray(partner_in_square(8))].tolist() == \
        np.asarray(batch["style"])[np.asarray(cross_partner(8))].tolist()
    cycled = model.style_code(model.style_features(restyled, m), m)
    np.testing.assert_allclose(float(terms["style_cycle"]),
                               np.mean(np.square(np.asarray(cycled) - np.asarray(code[np.asarray(cross_partner(8))]))),
                               rtol=1e-5)
    # No valid target: the pair term is zero and so is its gradient.
    none = {**batch, "target_valid": jnp.zeros(8, bool)}
    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, none, jax.random.key(0),
                                             LossConfig(recon=0.0, style_con=0.0, content_con=0.0, pair=1.0))[0])(params)
    assert all(float(jnp.abs(g).max()) == 0.0 for g in jax.tree.leaves(grads))


def test_label_conditioned_stylizer_takes_its_code_from_the_style_label():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, style_source="label")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    assert model.label_conditioned and model.style_table[...].shape == (8, 21, 16)
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    _, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), LossConfig(pair=1.0, velocity=0.0))
    code = model.style_table[...][batch["style"]]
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
    _, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), LossConfig(content_pre=1.0, pair=1.0))
    assert all(np.isfinite(float(v)) for v in terms.values())


def test_training_with_the_restyle_losses_logs_their_terms(tiny_cache, tmp_path):
    import json

    from jaxstyle.training import train
    config = tiny_config(tiny_cache, **{"loss.pair": 1.0, "loss.style_cycle": 1.0, "loss.style_swap": 1.0,
                                        "loss.file_units": 1.0, "model.output_residual": True,
                                        "model.injection": "residual", "train.generator": False,
                                        "loss.foot_contact": 1.0, "loss.action_adversary": 0.5,
                                        "loss.style_consistency": 1.0,
                                        "model.style_pool": "global"})
    train(config, tmp_path / "run")
    records = [json.loads(line) for line in (tmp_path / "run" / "metrics.jsonl").read_text().splitlines()]
    logged = [r for r in records if "stylizer/pair" in r]
    assert logged and all(np.isfinite(r["stylizer/pair"]) and r["stylizer/pair"] > 0 for r in logged)
    assert all("stylizer/style_cycle" in r for r in logged)
    assert all(np.isfinite(r["stylizer/foot_contact"]) and r["stylizer/foot_contact"] >= 0 for r in logged)
    assert all(np.isfinite(r["stylizer/action_adversary"]) and r["stylizer/action_adversary"] > 0 for r in logged)
    assert all(np.isfinite(r["stylizer/style_consistency"]) and r["stylizer/style_consistency"] >= 0 for r in logged)
    # the run loads back with its global style code and adversary, and restyles
    from jaxstyle import inference
    run = inference.load_run(tmp_path / "run")
    x = np.random.default_rng(0).normal(size=(2, run.window) + run.mean.shape).astype(np.float32)
    y = run.stylize(x, None, x[::-1], None)
    assert y.shape == x.shape and np.isfinite(y).all()
    assert run.style_code(x).shape == (2,) + run.mean.shape[:1] + (int(config.model.dim),)


def test_gradient_reversal_is_the_identity_with_a_negated_gradient():
    from jaxstyle.nn import gradient_reversal
    x = jnp.asarray([0.5, -2.0, 3.0])
    np.testing.assert_array_equal(gradient_reversal(x), x)
    g = jax.grad(lambda v: jnp.sum(jnp.sin(gradient_reversal(v) * 2.0)))(x)
    np.testing.assert_allclose(g, -2.0 * np.cos(2.0 * np.asarray(x)), rtol=1e-6)


def test_global_style_code_depends_only_on_the_pooled_features():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, style_pool="global")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    sf = jnp.asarray(np.random.default_rng(0).normal(size=(4, 8, 21, 16)), jnp.float32)
    code = model.style_code(sf, None)
    assert code.shape == (4, 21, 16)
    # Features moved between joints and frames with the same mean give the same code ...
    np.testing.assert_allclose(model.style_code(sf[:, ::-1, ::-1], None), code, atol=1e-5)
    # ... and the code still differs from joint to joint (a learned decoding per joint).
    assert float(jnp.abs(code[:, 0] - code[:, 1]).mean()) > 1e-3
    with pytest.raises(ValueError, match="style_pool"):
        ModelConfig(style_pool="frames")
    for pool in ("global", "prototype"):
        with pytest.raises(ValueError, match="neither loss.action_adversary nor a model.style_pool other than"):
            ModelConfig(style_source="label", style_pool=pool)
    with pytest.raises(ValueError, match="neither loss.action_adversary"):
        ModelConfig(style_source="label", action_adversary=True)


def test_action_adversary_learns_the_action_and_the_extractor_hides_it():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, action_adversary=True)
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, action_adversary=0.5)
    total, terms = jax.jit(stylizer_loss, static_argnums=(0, 4))(graphdef, params, batch, jax.random.key(0), loss_cfg)
    model = nnx.merge(graphdef, params)
    code = jax.jit(lambda v, k: model.style_code(model.style_features(v, k), k))(x, m)
    logits = model.action_logits(None, m, code)
    expected = -np.mean(jax.nn.log_softmax(logits)[np.arange(8), np.asarray(batch["action"])])
    np.testing.assert_allclose(float(terms["action_adversary"]), expected, rtol=1e-5)
    np.testing.assert_allclose(float(total), 0.5 * expected, rtol=1e-5)

    # Gradients of the term with and without the reversal, at the code and at the classifier's weights.
    adv_def, adv_params = nnx.split(model.action_adversary)

    def term(c, p, reverse):
        adv = nnx.merge(adv_def, p)
        logits = adv(c) if reverse else adv.fc2(jax.nn.gelu(adv.fc1(c.reshape(c.shape[0], -1))))
        return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(logits, batch["action"]))

    (code_r, params_r), (code_s, params_s) = (jax.grad(term, argnums=(0, 1))(code, adv_params, r) for r in (True, False))
    assert float(jnp.abs(code_s).max()) > 0
    np.testing.assert_allclose(code_r, -code_s, rtol=1e-5, atol=1e-8)  # the style extractor climbs the loss
    for a, b in zip(jax.tree.leaves(params_r), jax.tree.leaves(params_s)):  # the classifier descends it
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-8)


def _prototype_with_adversary():
    """A small prototype-code stylizer with the action adversary, and a batch for it."""
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=2, style_pool="prototype",
                      action_adversary=True)
    graphdef, params = state.create("stylizer", cfg, 0)
    return graphdef, params, _batch()


def test_action_adversary_of_the_prototype_code_reads_the_classifiers_input():
    # With one learned code per style, the code cannot hold the action; what can is the pooled SF
    # that the style classifier reads, so that is where the adversary looks and pushes back.
    graphdef, params, batch = _prototype_with_adversary()
    from flax import nnx
    x, m = batch["motion"], batch["mask"]
    model = nnx.merge(graphdef, params)
    assert model.action_adversary.fc1.kernel.shape == (16, 16)
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, action_adversary=1.0)
    _, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    sf = model.style_features(x, m)
    adv = model.action_adversary
    logits = adv.fc2(jax.nn.gelu(adv.fc1(model.pooled(sf, m))))
    expected = -np.mean(jax.nn.log_softmax(logits)[np.arange(8), np.asarray(batch["action"])])
    np.testing.assert_allclose(float(terms["action_adversary"]), expected, rtol=1e-5)

    # The style extractor gets the reversed gradient of what a plain classifier on pooled SF would give.
    def extractor_grad(reverse):
        def term(p):
            total, _ = stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)
            return total
        if reverse:
            return jax.grad(term)(params)["style_extractor"]

        def plain(p):
            mm = nnx.merge(graphdef, p)
            a = mm.action_adversary
            lg = a.fc2(jax.nn.gelu(a.fc1(mm.pooled(mm.style_features(x, m), m))))
            return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(lg, batch["action"]))
        return jax.grad(plain)(params)["style_extractor"]

    reversed_, straight = extractor_grad(True), extractor_grad(False)
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(straight)) > 0
    for a, b in zip(jax.tree.leaves(reversed_), jax.tree.leaves(straight)):
        np.testing.assert_allclose(a, -b, rtol=1e-4, atol=1e-7)


def test_style_adversary_reads_the_pooled_content_features_and_the_content_extractor_hides_the_style():
    config = tiny_config(None, **{"loss.style_adversary": 0.5})
    assert ModelConfig.from_config(config).style_adversary and LossConfig.from_config(config).style_adversary == 0.5
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=2, output_residual=True,
                      style_adversary=True)
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, style_adversary=0.5)
    total, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)

    def plain(p):  # the same classifier on the same features, with no reversal
        mm = nnx.merge(graphdef, p)
        a = mm.style_adversary
        features = mm.pooled(mm.content_features(x, m)[..., :-3], m)  # the learned channels only
        logits = a.fc2(jax.nn.gelu(a.fc1(features)))
        return jnp.mean(optax.softmax_cross_entropy_with_integer_labels(logits, batch["style"]))

    np.testing.assert_allclose(float(terms["style_adversary"]), float(plain(params)), rtol=1e-5)
    np.testing.assert_allclose(float(total), 0.5 * float(plain(params)), rtol=1e-5)
    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)[0])(params)
    straight = jax.grad(plain)(params)
    # the classifier descends its cross-entropy, the content extractor climbs it
    for a, b in zip(jax.tree.leaves(grads["style_adversary"]), jax.tree.leaves(straight["style_adversary"])):
        np.testing.assert_allclose(a, 0.5 * b, rtol=1e-4, atol=1e-7)
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(straight["content_extractor"])) > 0
    for a, b in zip(jax.tree.leaves(grads["content_extractor"]), jax.tree.leaves(straight["content_extractor"])):
        np.testing.assert_allclose(a, -0.5 * b, rtol=1e-4, atol=1e-7)


def test_action_confusion_trains_the_classifier_on_held_features_and_the_extractor_towards_uniform():
    graphdef, params, batch = _prototype_with_adversary()
    from flax import nnx
    x, m = batch["motion"], batch["mask"]
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, action_confusion=0.5)
    total, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    model = nnx.merge(graphdef, params)
    logits = model.action_adversary.logits(model.pooled(model.style_features(x, m), m))
    log_p = np.asarray(jax.nn.log_softmax(logits))
    expected_ce = -np.mean(log_p[np.arange(8), np.asarray(batch["action"])])
    np.testing.assert_allclose(float(terms["action_adversary"]), expected_ce, rtol=1e-5)
    np.testing.assert_allclose(float(terms["action_confusion"]), -log_p.mean(), rtol=1e-5)
    np.testing.assert_allclose(float(total), 0.5 * (expected_ce - log_p.mean()), rtol=1e-5)

    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)[0])(params)

    def plain(p, term):  # each term alone, with nothing held fixed
        mm = nnx.merge(graphdef, p)
        lp = jax.nn.log_softmax(mm.action_adversary.logits(mm.pooled(mm.style_features(x, m), m)))
        ce = -jnp.mean(lp[jnp.arange(8), batch["action"]])
        return 0.5 * (ce if term == "ce" else -jnp.mean(lp))

    ce_grads, uniform_grads = (jax.grad(plain)(params, t) for t in ("ce", "uniform"))
    for got, want in ((grads["action_adversary"], ce_grads["action_adversary"]),  # the classifier: CE only
                      (grads["style_extractor"], uniform_grads["style_extractor"])):  # the extractor: uniform only
        assert max(float(jnp.abs(w).max()) for w in jax.tree.leaves(want)) > 0
        for a, b in zip(jax.tree.leaves(got), jax.tree.leaves(want)):
            np.testing.assert_allclose(a, b, rtol=1e-4, atol=1e-7)
    with pytest.raises(ValueError, match="two forms of one adversary"):
        from jaxstyle.config import base_config
        config = base_config()
        config.loss.action_adversary, config.loss.action_confusion = 0.5, 0.5
        LossConfig.from_config(config)

def test_prototype_code_is_the_style_table_mixed_by_the_classifiers_probabilities():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=3, style_pool="prototype")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    assert not model.label_conditioned
    batch = _batch()
    x, m = batch["motion"], batch["mask"]
    style = batch["style"] % 3
    batch = {**batch, "style": style}
    sf = model.style_features(x, m)
    logits = model.style_logits(sf, m)
    assert logits.shape == (8, 3)
    weights = np.asarray(jax.nn.softmax(logits, axis=-1))
    table = np.asarray(model.style_table[...])
    np.testing.assert_allclose(model.style_code(sf, m), np.einsum("bs,sjd->bjd", weights, table), rtol=1e-5, atol=1e-6)
    # loss.style_class is the classifier's cross-entropy against the windows' style labels
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, style_class=2.0)
    total, terms = jax.jit(stylizer_loss, static_argnums=(0, 4))(graphdef, params, batch, jax.random.key(0), loss_cfg)
    expected = -np.mean(np.log(weights)[np.arange(8), np.asarray(style)])
    np.testing.assert_allclose(float(terms["style_class"]), expected, rtol=1e-5)
    np.testing.assert_allclose(float(total), 2.0 * expected, rtol=1e-5)
    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)[0])(params)
    assert float(jnp.abs(grads["style_classifier"]["kernel"][...]).max()) > 0
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grads["style_extractor"])) > 0
    # the code lies in the span of the table whatever the reference: a table of zeros gives zeros
    zeroed = nnx.merge(graphdef, params, copy=True)
    zeroed.style_table[...] = jnp.zeros_like(zeroed.style_table[...])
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
        _, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
        code = share * model.label_code(batch["style"]) + (1 - share) * model.style_code(model.style_features(x, m), m)
        expected = losses.reconstruction(model.inject(cf, code, m), x, m)
        np.testing.assert_allclose(float(terms["recon"]), float(expected), rtol=1e-5)
    # at 1 the reconstruction does not reach the classifier: only loss.style_class trains it
    loss_cfg = LossConfig(style_con=0.0, content_con=0.0, teacher_code=1.0)
    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)[0])(params)
    assert float(jnp.abs(grads["style_classifier"]["kernel"][...]).max()) == 0.0
    assert float(jnp.abs(grads["style_table"][...]).max()) > 0


def test_restyled_class_teaches_the_classifier_the_references_style_on_the_restyled_window():
    cfg = ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, num_styles=3, style_pool="prototype")
    graphdef, params = state.create("stylizer", cfg, 0)
    from flax import nnx
    model = nnx.merge(graphdef, params)
    batch = _batch()
    batch = {**batch, "style": jnp.asarray([0, 0, 2, 2, 1, 1, 0, 0], jnp.int32)}
    x, m = batch["motion"], batch["mask"]
    loss_cfg = LossConfig(recon=0.0, style_con=0.0, content_con=0.0, restyled_class=0.5)
    total, terms = stylizer_loss(graphdef, params, batch, jax.random.key(0), loss_cfg)
    partner = np.asarray(cross_partner(8))
    code = model.style_code(model.style_features(x, m), m)
    restyled = model.inject(model.content_features(x, m), code[partner], m)
    log_p = np.asarray(jax.nn.log_softmax(model.style_logits(model.style_features(restyled, m), m)))
    # labelled with the reference's style (the cross partner's), not the content's own
    expected = -np.mean(log_p[np.arange(8), np.asarray(batch["style"])[partner]])
    assert not np.allclose(expected, -np.mean(log_p[np.arange(8), np.asarray(batch["style"])]))
    np.testing.assert_allclose(float(terms["restyled_class"]), expected, rtol=1e-5)
    np.testing.assert_allclose(float(total), 0.5 * expected, rtol=1e-5)
    # the restyled window is data here: the reader learns, the injector and content extractor do not
    grads = jax.grad(lambda p: stylizer_loss(graphdef, p, batch, jax.random.key(0), loss_cfg)[0])(params)
    assert float(jnp.abs(grads["style_classifier"]["kernel"][...]).max()) > 0
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grads["style_extractor"])) > 0
    for part in ("style_injector", "content_extractor", "style_table"):
        assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grads[part])) == 0.0, part


@pytest.mark.parametrize("term", ["style_class", "teacher_code", "restyled_class"])
def test_prototype_terms_need_the_prototype_code(tiny_cache, term):
    config = tiny_config(tiny_cache, **{f"loss.{term}": 1.0})
    with pytest.raises(ValueError, match=f"loss.{term} acts on the style code of model.style_pool='prototype'"):
        ModelConfig.from_config(config)
    config = tiny_config(tiny_cache, **{"model.style_pool": "prototype", "loss.teacher_code": 1.5})
    with pytest.raises(ValueError, match="loss.teacher_code is a share of the label's code, from 0 to 1; got 1.5"):
        ModelConfig.from_config(config)
