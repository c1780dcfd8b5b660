"""A trained model and the calls that use it.

``Model`` is what is loaded: parameters, config, the dataset record (labels, standardisation, frame rate), the step
and, for an exported model, its card. ``load_run(DIR)`` restores a training run's latest checkpoint (read-only);
``load_pretrained()`` the model bundled with the package (or one written by ``python -m jaxstyle.export``). Both
return a ``Run``: the model with its jitted calls, which take and return NumPy arrays of standardised windows
(``style_code``, ``inject``, ``content_features``, ``generate``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import json
import pathlib
from typing import Any, Callable, Sequence

import jax
import ml_collections
import numpy as np
from flax import nnx

from jaxstyle import atomic, batching
from jaxstyle.config import upgrade
from jaxstyle.models import style_code
from jaxstyle.models.stylizer import LEGACY_PATHS
from jaxstyle.data import dataset as dataset_lib
from jaxstyle.data import synthetic
from jaxstyle.training import run_files, state
from jaxstyle.training.run_files import RunError


@dataclasses.dataclass
class Model:
    """The networks' parameters and the metadata of one trained model."""

    workdir: pathlib.Path
    config: ml_collections.ConfigDict
    info: dict[str, Any]
    step: int
    graphdefs: dict[str, nnx.GraphDef]
    params: dict[str, nnx.State]
    weights: str = "last"  # "average": the running average of the weights (train.ema); "last": the step's own
    card: dict[str, Any] | None = None  # an exported model's card (None for a training run)

    @property
    def styles(self) -> list[str]:
        return list(self.info["styles"])

    @property
    def actions(self) -> list[str]:
        return list(self.info["actions"])

    @property
    def joint_map(self) -> dict[str, str] | None:
        """The joint map of the training skeleton (a folder dataset trained with one), else None."""
        return self.info.get("joint_map")

    @property
    def fps(self) -> float:
        return float(self.info["fps"])

    @property
    def window(self) -> int:
        return int(self.info["window"])

    @property
    def trained_styles(self) -> list[str]:
        """The styles training drew windows of: all but train.exclude_styles."""
        excluded = run_files.excluded_styles(self.config, self.styles)
        return [s for i, s in enumerate(self.styles) if i not in excluded]

    @property
    def trained_actions(self) -> list[str]:
        """The actions the run had training windows of (all of them for runs that predate the record)."""
        frames = self.info.get("action_frames")
        return list(self.actions) if frames is None else [a for a in self.actions if a in frames]

    def action_frames(self, action: str) -> int:
        """The frames of one generated window of `action` that training fitted (``run_files.action_frames``).

        The whole window for actions whose training windows are full, and for runs that predate the record.
        """
        frames = self.info.get("action_frames", {}).get(action, self.window)
        return int(min(max(int(frames), 1), self.window))

    @property
    def mean(self) -> np.ndarray:
        return np.asarray(self.info["mean"], np.float32)

    @property
    def std(self) -> np.ndarray:
        return np.asarray(self.info["std"], np.float32)

    def has(self, branch: str) -> bool:
        return branch in self.params

    def require(self, branch: str) -> None:
        if branch not in self.params:
            raise RunError(f"{self.workdir}: this run has no trained {branch} "
                           f"(config.train.{branch} was False); retrain with it switched on")

    def normalize(self, positions: np.ndarray) -> np.ndarray:
        """Model inputs from canonical positions [..., J, 3]."""
        return dataset_lib.normalize(positions, self.mean, self.std)

    def denormalize(self, values: np.ndarray) -> np.ndarray:
        """Canonical positions [..., J, 3] from model values."""
        return dataset_lib.denormalize(values, self.mean, self.std)

    @property
    def label_conditioned(self) -> bool:
        """Whether the stylizer takes a style label instead of a reference (model.style_source "label")."""
        return self.config.model.style_source == "label"

    @functools.cached_property
    def stylizer_fingerprint(self) -> str:
        """A hash of the stylizer's parameters and standardisation: what a fitted style code belongs to."""
        self.require("stylizer")
        digest = hashlib.sha256()
        for leaf in jax.tree.leaves(self.params["stylizer"]) + [self.mean, self.std]:
            digest.update(np.ascontiguousarray(np.asarray(leaf, np.float32)).tobytes())
        return digest.hexdigest()[:16]

    @property
    def codes_per_style(self) -> bool:
        """Whether the stylizer holds a learned code per style label (the prototype code of the bundled model,
        and the label-conditioned bound): such a model restyles to a style named alone, without a reference."""
        return style_code.per_style(self.config.model)


STYLE_FILE_VERSION = 1


@dataclasses.dataclass(frozen=True)
class StyleCode:
    """A style code fitted to one model (``transfer.adapt``), as a style file holds it."""

    name: str
    code: np.ndarray          # [J, D] the code the injector takes
    model: str                # ``Model.stylizer_fingerprint`` of the model it was fitted to
    clips: tuple[str, ...]    # the clips it was fitted on
    fit: tuple[float, float] = (float("nan"), float("nan"))  # reconstruction error at the fit's first and last step
    source: str = "the style code"  # where it was read from, for messages

    def save(self, path: str | pathlib.Path) -> None:
        """Writes the style file (.npz, a few kilobytes), next to the destination and then moved into place."""
        with atomic.replacing(path) as tmp, open(tmp, "wb") as f:
            np.savez(f, version=STYLE_FILE_VERSION, name=self.name, code=self.code.astype(np.float32),
                     model=self.model, clips=json.dumps(list(self.clips)), fit=np.asarray(self.fit))

    @staticmethod
    def load(path: str | pathlib.Path) -> "StyleCode":
        """A style file written by ``save``; RunError naming the file when it is not one."""
        try:
            f = np.load(path, allow_pickle=False)
            if not isinstance(f, np.lib.npyio.NpzFile):
                raise ValueError("it holds a single array, not a style file's fields")
            with f:
                version = int(f["version"])
                if version != STYLE_FILE_VERSION:
                    raise RunError(f"{path}: style file version {version}; this jaxstyle reads version "
                                   f"{STYLE_FILE_VERSION}")
                code, clips, fit = np.asarray(f["code"]), json.loads(str(f["clips"])), np.asarray(f["fit"])
                if code.ndim != 2 or not np.issubdtype(code.dtype, np.floating) or not isinstance(clips, list) \
                        or fit.shape != (2,):
                    raise ValueError("its code, clips or fit have the wrong form")
                return StyleCode(name=str(f["name"]), code=code, model=str(f["model"]), clips=tuple(map(str, clips)),
                                 fit=(float(fit[0]), float(fit[1])), source=str(path))
        except FileNotFoundError:
            raise RunError(f"{path}: no such style file") from None
        except RunError:
            raise
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as e:
            raise RunError(f"{path}: not a jaxstyle style file (write one with jaxstyle adapt): {e}") from None

    def check(self, model: Model) -> np.ndarray:
        """The code, when it was fitted to `model`; RunError otherwise."""
        if self.model != model.stylizer_fingerprint:
            raise RunError(f"{self.source}: the style {self.name!r} was fitted to another model (stylizer {self.model}); "
                           f"this one is {model.stylizer_fingerprint} ({model.workdir}); fit it again with "
                           "jaxstyle adapt --ckpt for this model")
        return self.code


class Run(Model):
    """A model with its jitted calls (compiled once per shape)."""

    def _call(self, branch: str, fn: Callable) -> Callable:
        """fn(model, *args) of a branch's network as a jitted call of the arrays alone."""
        self.require(branch)
        return batching.bound(self.graphdefs[branch], fn, self.params[branch])

    def style_code(self, style: np.ndarray | None, mask: np.ndarray | None = None,
                   labels: np.ndarray | None = None) -> np.ndarray:
        """Style codes [B, J, D]: of standardised reference windows `style` [B, T, J, 3], or with `style` None
        the learned codes of the style `labels` [B] (models with ``codes_per_style``). A label-conditioned stylizer
        always takes the learned codes of the references' `labels`."""
        self.require("stylizer")
        if style is None or self.label_conditioned:
            if labels is None:
                raise RunError(f"{self.workdir}: this stylizer is conditioned on style labels "
                               "(model.style_source='label', the supervised bound); it cannot take its "
                               "style from a reference clip")
            if not self.codes_per_style:
                raise RunError(f"{self.workdir}: this stylizer takes its style code from a reference clip only "
                               "(the paper's per-joint code); a style named alone needs a run with a code per "
                               "style, such as model.style_pool='prototype' (configs/disentangle.py, the bundled "
                               "model)")
            table = np.asarray(jax.device_get(self.params["stylizer"]["style_code"]["table"][...]))
            return table[np.asarray(labels, np.int32)]
        return np.asarray(self._call("stylizer", _style_code)(style, _mask(mask, style)))

    def inject(self, content: np.ndarray, code: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Stylized windows [B, T, J, 3] from standardised content windows and style codes [B, J, D]."""
        return self.inject_features(self.content_features(content, mask), code, mask)

    def content_features(self, content: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Per-frame content features CF [B, T, J, D] of standardised content windows [B, T, J, 3]."""
        return np.asarray(self._call("stylizer", _content_features)(content, _mask(mask, content)))

    def inject_features(self, cf: np.ndarray, code: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
        """Stylized windows [B, T, J, 3] from content features CF [B, T, J, D] and style codes [B, J, D]."""
        return np.asarray(self._call("stylizer", _inject_features)(cf, code, _mask(mask, cf)))

    def generate(self, actions: np.ndarray, key: jax.Array, mask: np.ndarray | None = None) -> np.ndarray:
        """Standardised motions [B, T, J, 3] of actions [B]."""
        actions = np.asarray(actions, np.int32)
        mask = np.ones((len(actions), self.window), bool) if mask is None else mask
        return np.asarray(self._call("generator", _generate)(actions, key, mask))


def check_strength(strength: float) -> float:
    """A transfer strength as a float, or a ValueError naming it when it is not a finite number >= 0."""
    try:
        value = float(strength)
    except (TypeError, ValueError):
        raise ValueError(f"strength {strength!r}: give a number (1 is the reference's style)") from None
    if not np.isfinite(value) or value < 0:
        raise ValueError(f"strength {strength!r}: give a finite number >= 0 (0 keeps the content's own "
                         "style, 1 is the reference's, above 1 exaggerates it)")
    return value


def strengthened(own: np.ndarray, reference: np.ndarray, strength: float) -> np.ndarray:
    """The style code `strength` of the way from the content's own code to the reference's (past it above 1)."""
    return (own + strength * (reference - own)).astype(reference.dtype)


def _mask(mask, x):
    return np.ones(x.shape[:2], bool) if mask is None else np.asarray(mask, bool)


# The functions of a network that Run calls (module level: each is a key of batching.model_call's cache).

def _style_code(model, x, m):
    return model.style_code(model.style_features(x, m), m)


def _content_features(model, x, m):
    return model.content_features(x, m)


def _inject_features(model, cf, code, m):
    return model.inject(cf, code, m)


def _generate(model, actions, key, m):
    return model.sample(actions, key, m.shape[1], m)


def _abstract_branches(config: ml_collections.ConfigDict, info: dict[str, Any], source: pathlib.Path,
                       only: Sequence[str] | None = None):
    """Graph definitions and parameter shapes {branch: ...} of the branches a config trains (those in `only`)."""
    try:
        model_cfg = run_files.model_config(config, info["actions"], info.get("styles"))
        branches = [b for b in state.BRANCHES if bool(config.train[b]) and (only is None or b in only)]
    except (AttributeError, KeyError, ValueError, TypeError) as e:
        raise RunError(f"{source}: not a config this version can read ({e})") from None
    graphdefs, abstracts = {}, {}
    for branch in branches:
        graphdefs[branch], abstracts[branch] = state.abstract(branch, model_cfg)
    return graphdefs, abstracts


WEIGHTS = ("average", "last")


def load_run(workdir: str | pathlib.Path, step: int | None = None, weights: str = "average") -> Run:
    """The run in `workdir` at its latest checkpoint (or `step`); RunError with the reason otherwise.

    `weights` "average" takes the running average of the weights where the run kept one (train.ema), else the step's
    own; "last" always the step's own.
    """
    # orbax: only runs read from checkpoints need it
    from jaxstyle.training.checkpoint import Checkpoints, on_one_device
    from jaxstyle.training.steps import make_optimizer

    workdir = pathlib.Path(workdir)
    if weights not in WEIGHTS:
        raise RunError(f"weights must be one of {', '.join(WEIGHTS)}, got {weights!r}")
    if not workdir.is_dir():
        raise RunError(f"{workdir}: no such directory; pass the --workdir of a training run")
    ckpt_dir = workdir / "checkpoints"
    if not ckpt_dir.is_dir() or not any(p.name.isdigit() for p in ckpt_dir.iterdir()):
        raise RunError(f"{workdir}: holds no checkpoint (no {ckpt_dir.name}/<step>/); train first with "
                       f"`python train.py --config ... --workdir {workdir}`")
    config = run_files.read_config(workdir)
    info = run_files.read_dataset_info(workdir)
    graphdefs, abstracts = _abstract_branches(config, info, workdir / "config.json")
    try:
        tx = make_optimizer(float(config.train.learning_rate), float(config.train.grad_clip))
    except (AttributeError, KeyError, ValueError, TypeError) as e:
        raise RunError(f"{workdir / 'config.json'}: not a config this version can read ({e})") from None
    ckpt = Checkpoints(workdir, read_only=True)
    try:
        if step is not None and step not in ckpt.all_steps():
            raise RunError(f"{workdir}: has no checkpoint of step {step}; its steps are "
                           + (", ".join(map(str, ckpt.all_steps())) or "none"))
        step = ckpt.latest_step() if step is None else step
        if step is None:
            raise RunError(f"{workdir}: holds no finished checkpoint")
        try:
            trees = {b: {"params": a, "opt_state": jax.eval_shape(tx.init, a)} for b, a in abstracts.items()}
            restored = ckpt.restore(step, on_one_device(ckpt.restore_target(step, trees)))
        except Exception as e:  # orbax raises several types for a tree that does not fit
            raise RunError(f"{ckpt_dir / str(step)}: the checkpoint does not match its config.json "
                           f"({type(e).__name__}: {str(e)[:200]})") from None
    finally:
        ckpt.close()
    average = weights == "average" and all("ema" in restored[b] for b in abstracts)
    params = {b: restored[b]["ema" if average else "params"] for b in abstracts}
    return Run(workdir=workdir, config=config, info=info, step=int(restored["step"]),
               graphdefs=graphdefs, params=params, weights="average" if average else "last")


# -- the bundled model ---------------------------------------------------------------
# jaxstyle/pretrained holds parameters only (PARAMS_FILE), a card (CARD_FILE: config, data, split,
# standardisation, step, version, validation figures) and the skeleton in its rest pose; it is
# written from a run directory by ``python -m jaxstyle.export``.

PARAMS_FILE, CARD_FILE, SKELETON_FILE = "params.npz", "card.json", "skeleton.bvh"


def pretrained_dir() -> pathlib.Path:
    """The folder of the bundled model inside the installed package."""
    return pathlib.Path(__file__).resolve().parent / "pretrained"


def param_key(branch: str, path) -> str:
    """The name of one parameter array in PARAMS_FILE, e.g. 'stylizer/style_injector/out/kernel/value'."""
    return branch + "/" + jax.tree_util.keystr(tuple(path), simple=True, separator="/")


def flat_params(params: dict[str, nnx.State]) -> dict[str, np.ndarray]:
    """Every parameter array of a run by its ``param_key``."""
    return {param_key(branch, path): np.asarray(leaf) for branch, tree in params.items()
            for path, leaf in jax.tree_util.tree_leaves_with_path(tree)}


def read_card(directory: str | pathlib.Path) -> dict[str, Any]:
    """The card of an exported model; RunError when it is missing or damaged."""
    path = pathlib.Path(directory) / CARD_FILE
    if not path.is_file():
        raise RunError(f"{directory}: no {CARD_FILE}; this is not an exported model (write one with "
                       "`python -m jaxstyle.export --ckpt RUN_DIR`)")
    try:
        card = json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise RunError(f"{path}:{e.lineno}: the card is damaged ({e.msg})") from None
    missing = [k for k in ("config", "dataset", "step") if not isinstance(card, dict) or k not in card]
    if missing:
        raise RunError(f"{path}: the card lacks {', '.join(missing)}; export the model again")
    return card


def load_pretrained(directory: str | pathlib.Path | None = None, branches: Sequence[str] | None = None) -> Run:
    """The bundled model (or an exported one in `directory`) as a Run that ``transfer.stylize`` accepts.

    `branches` (e.g. ``("stylizer",)``) loads only those networks, which saves building the others' graphs (about a
    second at start-up); default: all.
    """
    directory = pretrained_dir() if directory is None else pathlib.Path(directory)
    card = read_card(directory)
    try:
        config = upgrade(card["config"], str(directory / CARD_FILE))
    except ValueError as e:
        raise RunError(str(e)) from None
    graphdefs, abstracts = _abstract_branches(config, card["dataset"], directory / CARD_FILE, branches)
    path = directory / PARAMS_FILE
    try:
        with np.load(path, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError) as e:
        raise RunError(f"{path}: cannot read the parameters ({e})") from None
    params = {b: jax.tree_util.tree_map_with_path(functools.partial(_param, arrays, path, b), abstract)
              for b, abstract in abstracts.items()}
    return Run(workdir=directory, config=config, info=card["dataset"], step=int(card["step"]),
               graphdefs=graphdefs, params=params, weights=card.get("weights", "last"), card=card)


# Where parameters lived in models exported before the stylizer was built from parts.
LEGACY_NAMES = {"/".join(("stylizer",) + new) + "/": "/".join(("stylizer",) + old) + "/" for new, old in LEGACY_PATHS}


def _param(arrays: dict[str, np.ndarray], source: pathlib.Path, branch: str, path, leaf) -> jax.Array:
    key = param_key(branch, path)
    for new, old in LEGACY_NAMES.items():
        if key not in arrays and key.startswith(new) and old + key[len(new):] in arrays:
            key = old + key[len(new):]
    if key not in arrays:
        raise RunError(f"{source}: has no parameter {key!r}; it was exported from another model version")
    value = arrays[key]
    if value.shape != tuple(leaf.shape) or value.dtype != leaf.dtype:
        raise RunError(f"{source}: parameter {key!r} is {value.dtype}{list(value.shape)}, the config "
                       f"needs {leaf.dtype}{list(leaf.shape)}")
    return jax.device_put(value)  # (jnp.asarray would compile a conversion for every shape)


def load_dataset(run: Run, cache_dir: str | None = None, data_dir: str | None = None) -> dataset_lib.MotionDataset:
    """The run's dataset (same files, settings and split), checked against dataset.json."""
    source = run.workdir / (CARD_FILE if run.card is not None else "dataset.json")
    spec = dataset_lib.DataSpec.from_saved(run.info["spec"], str(source))
    if data_dir:
        spec = dataclasses.replace(spec, data_dir=str(data_dir))
    cache_dir = cache_dir or (run.config.get("cache_dir") or None)
    ds = dataset_lib.load(spec, cache_dir)
    if ds.key != run.info["key"]:
        if spec.dataset == "synthetic":
            raise RunError(
                f"{run.workdir}: the embedded synthetic data has changed since this run was trained (generator "
                f"version {synthetic.VERSION}; cache key {ds.key} vs {run.info['key']}); retrain the run")
        raise RunError(
            f"{run.workdir}: the data at {spec.data_dir or 'synthetic'} no longer matches the data this "
            f"run was trained on (cache key {ds.key} vs {run.info['key']}); pass --data_dir with the "
            "original files")
    return ds
