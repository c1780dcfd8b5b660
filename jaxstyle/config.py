"""The default configuration; the files in configs/ start from it and override fields.

Every field can be overridden on the command line, e.g. ``--config.train.batch_size=40 --config.model.dim=32``; a
misspelt field is rejected.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import pathlib

import ml_collections


def from_file(path: str | pathlib.Path, arg: str | None = None) -> ml_collections.ConfigDict:
    """The config of a config file (its ``get_config``, given `arg` when there is one), as train.py's
    ``--config path[:arg]`` reads it; for configs built on other configs, the benches and the tests."""
    path = pathlib.Path(path)
    spec = importlib.util.spec_from_file_location(f"jaxstyle_config_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.get_config() if arg is None else module.get_config(arg)


def base_config() -> ml_collections.ConfigDict:
    """All fields with the paper's values where the paper gives them (section 4.2)."""
    c = ml_collections.ConfigDict()
    c.seed = 0
    c.dataset = "xia"            # "xia" (Xia BVH files in data_dir), "folder" (labelled BVH files in data_dir:
                                 # labels.csv or 100STYLE names, see jaxstyle/data/folder.py) or "synthetic" (embedded)
    c.data_dir = ""              # folder of BVH files (datasets "xia" and "folder")
    c.cache_dir = ""             # preprocessing cache; "" = $JAXSTYLE_CACHE or ~/.cache/jaxstyle

    c.data = ml_collections.ConfigDict()
    c.data.fps = 30.0            # frames per second after resampling (Xia is 120)
    c.data.window = 32           # frames per training window
    c.data.stride = 4            # frames between window starts
    c.data.val_fraction = 0.15   # file-level validation share (paper: 85/15)
    c.data.split_seed = 0
    c.data.synthetic_contents = 6   # synthetic: contents per action, each rendered in 8 styles
    c.data.synthetic_seed = 0
    c.data.synthetic_fps = 60.0
    c.data.joint_map = ""        # folder: JSON joint map {model joint: file joint}; "" = the built-in CMU/100STYLE maps

    c.model = ml_collections.ConfigDict()
    c.model.dim = 64             # D, feature size
    c.model.depth = 2            # L, stacked blocks
    c.model.heads = 4            # attention heads
    c.model.mlp_ratio = 2        # hidden units of every MLP = mlp_ratio * D
    c.model.latent_dim = 64      # generator latent z
    c.model.decoder_bases = 16   # generator: learned motion bases mixed by the latent code
    c.model.latent_prior = "normal"  # generator's z when sampling: "normal" N(0, I); "fitted" (not in the paper): per
                                     # action, a Gaussian fitted to the training windows' posteriors at every checkpoint
    c.model.sample_sigma = 0.0   # not in the paper: generated motions low-passed over time by a Gaussian of this many
                                 # frames (its standard deviation) when sampling; training is unchanged (0: off)
    c.model.blocks = "both"      # "both" (SA and TA), "spatial" (SA only), "temporal" (TA only)
    c.model.layer_norm = True    # pre-LayerNorm in SA/TA blocks
    c.model.projection_head = True  # MLP head before each contrastive loss (as in Khosla et al.)
    c.model.content_residual = False  # SAIN/TAIN: keep the un-normalised stream (IN only before attention/MLP)
    c.model.injection = "adain"  # "residual": TADA/SADA edit the content's statistics instead of replacing them
    c.model.output_residual = False  # the stylizer outputs content + a learned change (CF carries the content)
    c.model.path_transform = False  # with output_residual: the content's root ground path is turned and stretched
                                    # about its first frame by a learned 2x2 map per window before the change is added
    c.model.style_source = "reference"  # "label": a learned code per style label (the supervised bound)
    c.model.style_pool = "joint"  # style code of a reference: "joint", the paper's per-joint mean of SF over frames;
                                  # "prototype": learned per-style codes mixed by a style classifier of the reference

    c.loss = ml_collections.ConfigDict()
    c.loss.temperature = 0.8     # tau of both supervised contrastive losses
    c.loss.recon = 1.0           # stylizer self-reconstruction
    c.loss.style_con = 1.0       # style contrastive loss on SF (style labels)
    c.loss.content_con = 1.0     # content contrastive loss on CF (action labels)
    c.loss.content_pre = 0.0     # content preservation (ablations c, f, g)
    c.loss.style_swap = 0.0      # not in the paper: rebuild x from a same-style, other-action window's style code
    c.loss.pair = 0.0            # not in the paper: restyled window vs the same content in the reference's style
    c.loss.style_cycle = 0.0     # not in the paper: style code of the restyled window vs the reference's code
    c.loss.file_units = 0.0      # not in the paper: 1 = stylizer position errors weighed as in file units
    c.loss.style_class = 0.0     # not in the paper: style classifier of model.style_pool="prototype" (cross-entropy)
    c.loss.teacher_code = 0.0    # not in the paper: share of the reference's label code in training's prototype code
    c.loss.velocity = 1.0        # weight of the velocity term inside both reconstruction losses
    c.loss.gen_recon = 1.0       # generator reconstruction
    c.loss.kl = 1e-2             # generator KL weight

    c.train = ml_collections.ConfigDict()
    c.train.generator = True     # train the motion generator branch
    c.train.stylizer = True      # train the stylizer branch
    c.train.exclude_styles = ""  # not in the paper: styles (comma-separated names) whose windows training never draws,
                                 # for a style the model must learn by jaxstyle adapt (the split and standardisation
                                 # are unchanged); "" none
    c.train.batch_size = 20
    c.train.learning_rate = 1e-3
    c.train.ema = 0.0            # not in the paper: decay per step of a running average of the weights, which the run is used with (0: off)
    c.train.grad_clip = 1.0      # global-norm clipping; 0 disables
    c.train.num_steps = 3000
    c.train.log_every = 100
    c.train.eval_every = 500
    c.train.checkpoint_every = 500
    c.train.keep_checkpoints = 3

    c.distributed = ""           # multi-host training: "" off; "auto": jax.distributed's own detection (Slurm,
                                 # Open MPI, TPU); "HOST:PORT,N,I": coordinator, N processes, this one's id I
    return c


# Options that earlier versions had, each at the one value this version runs with (RESULTS.md, "Removed
# options", names the last commit that had them). A saved config holding one at that value reads as
# today's; at any other value it cannot be run by this version.
LAST_COMMIT_WITH_REMOVED = "4a19636"
REMOVED = {
    "data.floor": True, "data.origin": True, "data.facing": True, "data.placement": "window",
    "data.representation": "local", "loss.foot_contact": 0.0, "loss.style_consistency": 0.0,
    "loss.action_adversary": 0.0, "loss.action_confusion": 0.0, "loss.style_adversary": 0.0,
    "loss.restyled_class": 0.0, "loss.root_path": 0.0, "train.lr_decay": 0.0, "train.clip_scope": "global",
    "train.mirror": 0.0, "train.progress_bar": None,  # None: any value (it changed nothing the run computed)
}
REMOVED_VALUES = {"model.style_pool": "global"}


def upgrade(saved: ml_collections.ConfigDict | dict, source: str = "config") -> ml_collections.ConfigDict:
    """A saved config (a run's config.json, a model card's) as this version reads it: removed options dropped
    where they hold the value this version runs with, options added since at their defaults. ValueError naming the
    option where the saved run used a setting this version no longer has, or one it does not know."""
    values = saved.to_dict() if isinstance(saved, ml_collections.ConfigDict) else dict(saved)
    defaults = base_config().to_dict()
    for section, value in values.items():
        if section not in defaults or (isinstance(defaults[section], dict) != isinstance(value, dict)
                                       and section != "distributed"):
            raise ValueError(f"{source}: {section!r} is not an option this version has (written by another "
                             "version?)")
    values = {k: dict(v) if isinstance(v, dict) else v for k, v in values.items()}
    if isinstance(values.get("distributed"), dict):  # the one setting that was a section
        old = values["distributed"]
        values["distributed"] = "" if not old.get("enabled") else (
            "auto" if not old.get("coordinator_address") or old.get("num_processes", 0) < 1 else
            f"{old['coordinator_address']},{old['num_processes']},{old.get('process_id', -1)}")
    _drop_removed(values, source)
    for section, value in values.items():
        if not isinstance(value, dict):
            defaults[section] = value
            continue
        unknown = sorted(set(value) - set(defaults[section]))
        if unknown:
            raise ValueError(f"{source}: {', '.join(f'{section}.{k}' for k in unknown)}: not an option this "
                             "version has (written by another version?)")
        defaults[section].update(value)
    return ml_collections.ConfigDict(defaults)


def _drop_removed(values: dict, source: str) -> None:
    """Drops the removed options from `values` (in place); ValueError where one is set otherwise than kept."""
    for name, kept in REMOVED.items():
        section, key = name.split(".")
        value = values.get(section, {}).pop(key, kept)
        if kept is not None and value != kept:
            raise ValueError(f"{source}: {name}={value!r} is an option this version no longer has (only "
                             f"{kept!r}); the last commit with it is {LAST_COMMIT_WITH_REMOVED}")
    for name, gone in REMOVED_VALUES.items():
        section, key = name.split(".")
        if values.get(section, {}).get(key) == gone:
            raise ValueError(f"{source}: {name}={gone!r} is a setting this version no longer has; the last "
                             f"commit with it is {LAST_COMMIT_WITH_REMOVED}")


def record_type(name: str, section: str, extra: tuple = (), namespace: dict | None = None) -> type:
    """A frozen dataclass whose fields are the options of `section` of the base config, with their defaults
    (written only there), plus the `extra` (name, type, default) fields a config does not hold."""
    defaults = base_config()[section]
    fields = [(k, type(v), dataclasses.field(default=v)) for k, v in defaults.items()]
    fields += [(k, t, dataclasses.field(default=v)) for k, t, v in extra]
    return dataclasses.make_dataclass(name, fields, frozen=True, namespace=namespace or {})
