"""The files beside the checkpoints that make a run directory self-contained (eval.py and the cli rebuild
everything from them): config.json (resolved), dataset.json (cache key, settings, labels, standardisation, split,
joint map), train.txt/val.txt and skeleton.bvh (the template for BVH output)."""

from __future__ import annotations

import dataclasses
import json
import pathlib
from typing import Any

import ml_collections
import numpy as np

from jaxstyle import bvh, retarget
from jaxstyle.config import upgrade
from jaxstyle.data import MotionDataset, synthetic
from jaxstyle.models import ModelConfig

class RunError(ValueError):
    """A run directory that cannot be used; the message says why and what to do."""


def excluded_styles(config: ml_collections.ConfigDict, styles) -> tuple[int, ...]:
    """The style ids of train.exclude_styles (comma-separated names of `styles`); RunError naming an unknown one."""
    names = [n.strip() for n in str(config.train.get("exclude_styles", "")).split(",") if n.strip()]
    unknown = [n for n in names if n not in styles]
    if unknown:
        raise RunError(f"train.exclude_styles: unknown style(s) {', '.join(map(repr, unknown))}; the data's styles "
                       f"are {', '.join(styles)}")
    excluded = tuple(sorted({list(styles).index(n) for n in names}))
    if len(styles) - len(excluded) < 2:
        raise RunError(f"train.exclude_styles={config.train.exclude_styles!r} leaves fewer than 2 of the data's "
                       f"{len(styles)} styles; training needs two")
    return excluded


def training_windows(config: ml_collections.ConfigDict, ds: MotionDataset) -> np.ndarray:
    """The windows training draws: the split's training windows less those of train.exclude_styles."""
    train = np.asarray(ds.train_indices)
    excluded = excluded_styles(config, ds.styles)
    return train[~np.isin(ds.style[train], excluded)] if excluded else train


def model_config(config: ml_collections.ConfigDict, actions, styles=None) -> ModelConfig:
    """The networks' sizes: the config's model section and window length, and the data's numbers of actions
    and (when given) styles."""
    cfg = dataclasses.replace(ModelConfig.from_config(config), num_actions=len(actions))
    return cfg if styles is None else dataclasses.replace(cfg, num_styles=len(styles))


def write(workdir: pathlib.Path, config: ml_collections.ConfigDict, ds: MotionDataset) -> None:
    """Writes config.json, dataset.json, the split files and skeleton.bvh."""
    workdir.mkdir(parents=True, exist_ok=True)
    (workdir / "config.json").write_text(config.to_json_best_effort(indent=1, sort_keys=True) + "\n")
    info = {
        "dataset": ds.spec.dataset, "key": ds.key, "spec": dataclasses.asdict(ds.spec),
        "styles": list(ds.styles), "actions": list(ds.actions),
        "fps": ds.spec.fps, "window": ds.spec.window, "height": ds.height,
        "mean": np.asarray(ds.mean).tolist(), "std": np.asarray(ds.std).tolist(),
        "train_files": ds.train_files, "val_files": ds.val_files,
        "train_windows": int(len(ds.train_indices)), "val_windows": int(len(ds.val_indices)),
        "synthetic": ds.spec.dataset == "synthetic",
        "action_frames": action_frames(ds, training_windows(config, ds)),
    }
    if ds.spec.joint_map:
        info["joint_map"] = retarget.load_map(ds.spec.joint_map)
    (workdir / "dataset.json").write_text(json.dumps(info, indent=1) + "\n")
    (workdir / "train.txt").write_text("".join(f + "\n" for f in ds.train_files))
    (workdir / "val.txt").write_text("".join(f + "\n" for f in ds.val_files))
    bvh.write(workdir / "skeleton.bvh", skeleton_template(ds))


def action_frames(ds: MotionDataset, train: np.ndarray | None = None) -> dict[str, int]:
    """Per action with training windows (`train`, default the split's), their median valid frames: the generator's
    frames past it are never fitted (Xia's punches: 20-25 of 32 frames)."""
    train = np.asarray(ds.train_indices if train is None else train)
    actions, lengths = np.asarray(ds.action)[train], np.asarray(ds.lengths)[train]
    return {name: int(np.median(lengths[actions == a])) for a, name in enumerate(ds.actions)
            if (actions == a).any()}


def skeleton_template(ds: MotionDataset) -> bvh.Motion:
    """One frame of the skeleton the data came from: a training file, or the synthetic skeleton."""
    if ds.spec.dataset in ("xia", "folder"):
        first = pathlib.Path(ds.spec.data_dir) / ds.train_files[0]
        return bvh.select_frames(bvh.read(first), slice(0, 1))
    rest = np.zeros((1, len(synthetic.NAMES), 4))
    rest[..., 0] = 1.0
    root = np.array([[0.0, float(-synthetic.rest_offsets()[:, 1].min()), 0.0]])
    return synthetic.motion_from_rotations(rest, root, synthetic.rest_offsets(), 1.0 / ds.spec.fps)


def read_config(workdir: str | pathlib.Path) -> ml_collections.ConfigDict:
    """The config a run was trained with."""
    path = pathlib.Path(workdir) / "config.json"
    if not path.is_file():
        raise RunError(f"{workdir}: no config.json; this is not a jaxstyle run directory "
                       "(train one with `python train.py --config ... --workdir DIR`)")
    try:
        return upgrade(json.loads(path.read_text()), str(path))
    except json.JSONDecodeError as e:
        raise RunError(f"{path}:{e.lineno}: config.json is damaged ({e.msg})") from None
    except ValueError as e:
        raise RunError(str(e)) from None


def read_dataset_info(workdir: str | pathlib.Path) -> dict[str, Any]:
    path = pathlib.Path(workdir) / "dataset.json"
    if not path.is_file():
        raise RunError(f"{workdir}: no dataset.json beside the checkpoints; the run directory is "
                       "incomplete (retrain, or copy the whole directory)")
    return json.loads(path.read_text())


def _flatten(d: Any, prefix: str = "") -> dict[str, Any]:
    if isinstance(d, dict):
        out = {}
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
        return out
    return {prefix[:-1]: d}


def config_differences(saved: ml_collections.ConfigDict, current: ml_collections.ConfigDict,
                       sections: tuple[str, ...] | None = None) -> list[str]:
    """'field: saved -> current' for every differing field (of `sections`, or all)."""
    a, b = _flatten(saved.to_dict()), _flatten(current.to_dict())
    keys = sorted(set(a) | set(b))
    if sections is not None:
        keys = [k for k in keys if k.split(".")[0] in sections]
    return [f"{k}: {a.get(k, '<missing>')!r} -> {b.get(k, '<missing>')!r}" for k in keys if a.get(k) != b.get(k)]
