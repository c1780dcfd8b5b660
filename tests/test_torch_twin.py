"""The PyTorch twin of bench/torch_twin.py computes what our networks compute, on the same weights and batch.

So bench/bench_twin.py compares two frameworks on one computation. Skipped
when torch (the optional `bench` extra) is absent.
"""

import importlib.util
import pathlib

import numpy as np
import pytest

torch = pytest.importorskip("torch",
                            reason="torch is absent: the twin needs the optional extra (pip install -e .[bench])")

import jax  # noqa: E402
from flax import nnx  # noqa: E402

from jaxstyle.models import ModelConfig  # noqa: E402
from jaxstyle.training import state  # noqa: E402
from jaxstyle.training.losses_config import LossConfig  # noqa: E402
from jaxstyle.training.steps import LOSSES  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[1]


def _load(path: pathlib.Path):
    """A bench/ file as a module (bench/ is not a package)."""
    spec = importlib.util.spec_from_file_location(path.stem, path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


twin = _load(REPO / "bench" / "torch_twin.py")

PAPER = (ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8), LossConfig())
# Every model option the twin mirrors and every optional loss term on.
VARIANT = (ModelConfig(frames=8, dim=16, depth=1, heads=2, latent_dim=8, content_residual=True,
                       injection="residual", output_residual=True, layer_norm=False),
           LossConfig(content_pre=1.0, style_swap=1.0, pair=1.0, style_cycle=1.0, file_units=1.0,
                      scale=tuple(np.linspace(0.5, 1.5, 63))))


def _batch(b=8, t=8, seed=0):
    rng = np.random.default_rng(seed)
    return {"motion": rng.normal(size=(b, t, 21, 3)).astype(np.float32),
            "mask": np.arange(t)[None] < np.array([8, 5, 8, 3, 8, 8, 6, 8])[:b, None],
            "style": np.array([0, 0, 1, 1, 2, 2, 0, 1], np.int32)[:b],
            "action": np.array([0, 1, 0, 1, 2, 0, 2, 1], np.int32)[:b],
            "target": rng.normal(size=(b, t, 21, 3)).astype(np.float32),
            "target_valid": np.arange(b) % 3 != 0}


def _close(ours, theirs, what):
    np.testing.assert_allclose(np.asarray(theirs.detach()), np.asarray(ours), atol=1e-4, rtol=1e-4, err_msg=what)


def _ours(branch, graphdef, params, batch, key, loss_cfg):
    """Loss, terms and gradients, and the networks' outputs, in one jitted call (one compilation)."""
    def outputs(p):
        model, x, m = state.merge(graphdef, p), batch["motion"], batch["mask"]
        if branch == "generator":
            return model(x, m, batch["action"], key)
        sf, cf = model.style_features(x, m), model.content_features(x, m)
        return sf, cf, model.inject(cf, model.style_code(sf, m), m)

    def run(p):
        loss = jax.value_and_grad(lambda q: LOSSES[branch](graphdef, q, batch, key, loss_cfg), has_aux=True)(p)
        return loss, outputs(p)

    return jax.jit(run)(params)


def _theirs(branch, net, batch, key, loss_cfg, latent_dim):
    tb = twin.to_torch(batch)
    x, m = tb["motion"], tb["mask"]
    if branch == "generator":
        tb["noise"] = torch.from_numpy(np.array(jax.random.normal(key, (x.shape[0], latent_dim))))
        outs = net(x, m, tb["action"], tb["noise"])
    else:
        sf, cf = net.style_extractor(x, m), net.content_features(x, m)
        outs = (sf, cf, net.style_injector(cf, twin.pool_time(sf, m), m))
    total, terms = twin.LOSSES[branch](net, tb, loss_cfg)
    total.backward()
    return (total, terms), outs


def _flat(tree) -> dict[str, np.ndarray]:
    """{dotted parameter path: array} of an nnx state (the twin's flax_path names)."""
    return {jax.tree_util.keystr(path, simple=True, separator="."): np.array(x)
            for path, x in jax.tree_util.tree_leaves_with_path(nnx.to_pure_dict(tree))}


OUTPUTS = {"stylizer": ("style features", "content features", "stylized motion"),
           "generator": ("reconstruction", "posterior mean", "posterior log-variance")}


@pytest.mark.parametrize("branch", ["stylizer", "generator"])
@pytest.mark.parametrize("setting", [PAPER, VARIANT], ids=["paper", "variant"])
def test_twin_outputs_loss_terms_and_gradients_equal_ours(branch, setting):
    model_cfg, loss_cfg = setting
    batch, key = _batch(), jax.random.key(3)
    graphdef, params = state.create(branch, model_cfg, 0)
    net = twin.twin_of(branch, model_cfg, params)
    ((total, terms), grads), outs = _ours(branch, graphdef, params, batch, key, loss_cfg)
    (t_total, t_terms), t_outs = _theirs(branch, net, batch, key, loss_cfg, model_cfg.latent_dim)
    for what, a, b in zip(OUTPUTS[branch], outs, t_outs):
        _close(a, b, what)
    assert set(t_terms) == set(terms)
    if branch == "stylizer" and setting is VARIANT:
        assert {"content_pre", "style_swap", "pair", "style_cycle"} <= set(terms)
    for name, value in terms.items():
        _close(value, t_terms[name], f"loss term {name}")
    _close(total, t_total, "total loss")
    # The backward pass is the same computation too: every gradient, by parameter, to 1e-3 of its largest entry
    # (float32 sums in another order).
    flat = _flat(grads)
    assert len(flat) == len(list(net.parameters()))
    for name, p in net.named_parameters():
        source, transpose = twin.flax_path(net, name)
        ours = flat[source].T if transpose else flat[source]
        scale = max(float(np.abs(ours).max()), 1e-3)
        np.testing.assert_allclose(p.grad.numpy(), ours, atol=1e-3 * scale, rtol=0,
                                   err_msg=f"gradient of {source}")


def test_weights_of_another_shape_are_refused_by_name():
    graphdef, params = state.create("stylizer", PAPER[0], 0)
    wider = ModelConfig(frames=8, dim=32, depth=1, heads=2, latent_dim=8)
    refusal = r"parameter style_extractor\.embed\.\w+: Flax shape \(.*16\), twin shape \(.*32\)"
    with pytest.raises(ValueError, match=refusal):
        twin.twin_of("stylizer", wider, params)


@pytest.mark.parametrize("branch", ["stylizer", "generator"])
def test_two_clipped_adam_steps_at_the_benchmarks_sizes_equal_the_twins(branch):
    """bench/bench_twin.py's computation itself, at the paper's sizes (batch 20, 32 frames, D 64, L 2): two train
    steps with the gradients clipped to a global norm below theirs, then Adam. Adam's first step is blind to a
    gradient's scale; the second mixes two gradients clipped by different factors, so wrong clipping shows."""
    from jaxstyle.config import base_config
    from jaxstyle.training.steps import make_optimizer, make_train_step
    random_batch = _load(REPO / "bench" / "common.py").random_batch
    config = base_config()
    model_cfg, loss_cfg = ModelConfig.from_config(config), LossConfig.from_config(config)
    lr, clip = float(config.train.learning_rate), 0.05  # small enough that the clipping acts
    graphdef, params = state.create(branch, model_cfg, 0)
    net = twin.twin_of(branch, model_cfg, params)
    tx = make_optimizer(lr, clip)
    start, step = _flat(params), make_train_step(branch, graphdef, tx, loss_cfg)  # (the step donates its inputs)
    t_step, _ = twin.make_train_step(branch, net, loss_cfg, lr, clip)
    opt_state, norms = tx.init(params), []
    for seed in (0, 1):
        batch, key = random_batch(20, 32, np.random.default_rng(seed)), jax.random.key(3 + seed)
        params, opt_state, terms = step(params, opt_state, batch, key)
        tb = twin.to_torch(batch)
        if branch == "generator":
            tb["noise"] = torch.from_numpy(np.array(jax.random.normal(key, (20, model_cfg.latent_dim))))
        t_terms = t_step(tb)
        assert float(t_terms["grad_norm"]) > clip and float(terms["grad_norm"]) > clip
        np.testing.assert_allclose(float(t_terms["grad_norm"]), float(terms["grad_norm"]), rtol=1e-3)
        np.testing.assert_allclose(float(t_terms["loss"]), float(terms["loss"]), rtol=1e-4)
        norms.append(float(terms["grad_norm"]))
    # the two clipping factors differ (a twin that did not clip, tried once, agreed on 17 % of the weights)
    assert abs(norms[0] - norms[1]) > 0.05 * max(norms), norms
    flat, moved = _flat(params), 0
    for name, p in net.named_parameters():
        source, transpose = twin.flax_path(net, name)
        ours, first = (flat[source].T, start[source].T) if transpose else (flat[source], start[source])
        # Each weight moves by up to 2 lr: the two agree to a small share of lr, except where a gradient is so
        # close to zero that float sums in another order flip its sign
        ours, theirs = ours - first, p.detach().numpy() - first
        agree = np.abs(ours - theirs) <= 0.02 * lr
        assert agree.mean() >= 0.99, (source, agree.mean())
        moved += int((np.abs(ours) > 0.5 * lr).sum())
    assert moved > 0
