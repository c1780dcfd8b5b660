"""The shipped configs: each loads, the paper's stays the paper's, the restyling variants switch on their levers."""

import pathlib

import pytest

from jaxstyle.config import from_file
from jaxstyle.models import ModelConfig
from jaxstyle.training.losses_config import LossConfig

CONFIGS = pathlib.Path(__file__).resolve().parents[1] / "configs"


def _get(name, arg=None):
    return from_file(CONFIGS / f"{name}.py", arg)


def test_paper_configs_keep_every_option_of_ours_off():
    for config in (_get("xia"), _get("quickstart"), _get("ablation", "full"), _get("ablation", "full,xia")):
        model, loss = ModelConfig.from_config(config), LossConfig.from_config(config)
        assert (model.injection, model.output_residual, model.content_residual, model.style_source) == \
            ("adain", False, False, "reference")
        assert loss.pair == loss.style_cycle == loss.style_swap == loss.file_units == 0.0
        assert loss.style_class == loss.teacher_code == 0.0
        assert model.style_pool == "joint" and not model.path_transform
        assert model.latent_prior == "normal" and config.loss.kl == 1e-2 and model.sample_sigma == 0.0
        assert config.train.ema == 0.0


def test_a_saved_config_with_a_removed_option_reads_at_its_kept_value_and_is_refused_at_another():
    from jaxstyle.config import LAST_COMMIT_WITH_REMOVED, base_config, upgrade
    saved = base_config().to_dict()
    saved["train"]["mirror"], saved["data"]["representation"] = 0.0, "local"
    saved["distributed"] = {"enabled": False, "coordinator_address": "", "num_processes": 0, "process_id": -1}
    del saved["loss"]["teacher_code"]  # an option added after the run: read at its default
    assert upgrade(saved).to_dict() == base_config().to_dict()
    saved["train"]["mirror"] = 0.5
    with pytest.raises(ValueError, match=f"run.json: train.mirror=0.5 .*{LAST_COMMIT_WITH_REMOVED}"):
        upgrade(saved, "run.json")
    with pytest.raises(ValueError, match="model.style_pool='global'"):
        upgrade({"model": {"style_pool": "global"}})
    with pytest.raises(ValueError, match="run.json: model.bogus: not an option this version has"):
        upgrade({"model": {"bogus": 1}}, "run.json")
    with pytest.raises(ValueError, match="run.json: 'model' is not an option"):
        upgrade({"model": 3}, "run.json")


def test_option_records_take_their_fields_and_defaults_from_the_config():
    from jaxstyle.config import base_config
    from jaxstyle.data.dataset import DataSpec
    base = base_config()
    for record, section in ((ModelConfig, "model"), (LossConfig, "loss"), (DataSpec, "data")):
        made = record()
        for key, value in base[section].items():
            assert getattr(made, key) == value, (section, key)


@pytest.mark.parametrize("variant,dataset,generator", [("xia", "xia", True), ("synthetic", "synthetic", False),
                                                       ("unpaired", "synthetic", False),
                                                       ("bound", "synthetic", False)])
def test_restyling_variants(variant, dataset, generator):
    config = _get("disentangle", variant)
    assert config.dataset == dataset and bool(config.train.generator) == generator
    model, loss = ModelConfig.from_config(config), LossConfig.from_config(config)
    assert model.injection == "residual" and model.output_residual and model.content_residual
    assert loss.file_units == 1.0
    assert (loss.pair > 0) == (variant != "unpaired")
    assert (model.style_source == "label") == (variant == "bound")
    if variant == "bound":
        assert loss.style_con == loss.style_cycle == loss.style_swap == 0.0
    # The two restyling models mix learned style prototypes and train without the style-cycle and swap
    # terms; the unpaired ablation keeps the per-joint code with both.
    assert (model.style_pool == "prototype") == (loss.style_class > 0) == (variant in ("xia", "synthetic"))
    if variant in ("xia", "synthetic", "unpaired"):
        assert (loss.style_cycle > 0) == (loss.style_swap > 0) == (variant == "unpaired")
    # Only the synthetic restyling model trains its injector on the label's row (on Xia it cost SRA).
    assert (loss.teacher_code == 1.0) == (variant == "synthetic")
    # The synthetic models that get a code per style map the content's root path; the Xia model does not.
    assert model.path_transform == (variant in ("synthetic", "bound"))
    # The synthetic restyling model and the bound train as long as their figures in RESULTS.md.
    assert config.train.num_steps == {"synthetic": 6000, "bound": 3000}.get(variant, config.train.num_steps)
    assert (config.train.num_steps >= 3000) == (variant in ("synthetic", "bound"))
    # Only the synthetic restyling model is used with the running average of its weights.
    assert config.train.ema == (0.999 if variant == "synthetic" else 0.0)
    # Only the Xia model trains the generator, and samples it from the fitted prior with the weaker KL term,
    # low-passing its samples over time.
    assert (model.latent_prior == "fitted") == (config.loss.kl == 1e-3) == (variant == "xia")
    assert model.sample_sigma == (1.5 if variant == "xia" else 0.0)


def test_unknown_variant_is_named():
    with pytest.raises(ValueError, match="'paper'.*xia, synthetic, unpaired, bound"):
        _get("disentangle", "paper")


# The options every run sets (sizes, data, schedule, the paper's own losses) and the switches that give back
# the paper's exact form; every other option must be used by a shipped config or the bundled model.
INFRASTRUCTURE = {
    "seed", "dataset", "data_dir", "cache_dir", "distributed", "data.fps", "data.window", "data.stride",
    "data.val_fraction", "data.split_seed", "data.synthetic_contents", "data.synthetic_seed",
    "data.synthetic_fps", "data.joint_map", "model.dim", "model.depth", "model.heads", "model.mlp_ratio",
    "model.latent_dim", "model.decoder_bases", "model.layer_norm", "model.projection_head",
    "loss.temperature", "loss.recon", "loss.style_con", "loss.content_con", "loss.velocity", "loss.gen_recon",
    "loss.kl", "train.generator", "train.stylizer", "train.batch_size", "train.learning_rate", "train.grad_clip",
    "train.num_steps", "train.log_every", "train.eval_every", "train.checkpoint_every", "train.keep_checkpoints",
    "train.exclude_styles",  # which windows a run may draw, as data.split_seed: the leave-one-style-out table
}


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k: v})
    return out


def test_every_option_beyond_the_papers_is_used_by_a_shipped_config_or_the_bundled_model():
    import importlib.util
    import json

    from jaxstyle.config import base_config
    from jaxstyle.inference import pretrained_dir
    shipped = [_get("xia"), _get("quickstart")]
    for name in ("ablation", "disentangle"):
        spec = importlib.util.spec_from_file_location(name, CONFIGS / f"{name}.py")
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        shipped += [_get(name, variant) for variant in module.VARIANTS]
    values = [_flat(c.to_dict()) for c in shipped]
    values.append(_flat(json.loads((pretrained_dir() / "card.json").read_text())["config"]))
    defaults = _flat(base_config().to_dict())
    assert INFRASTRUCTURE <= set(defaults)
    unused = [k for k in defaults
              if k not in INFRASTRUCTURE and all(v.get(k, defaults[k]) == defaults[k] for v in values)]
    assert not unused, f"options no shipped config or the bundled model uses: {unused}"
