"""Datasets of motion windows: the real Xia files or the embedded synthetic set, preprocessed and cached.

``load(spec)`` returns a ``MotionDataset``: windows of canonical world
positions of the 21 model joints with masks, labels, the file-level split and
the standardisation statistics of the training split. The arrays are cached
(see ``jaxstyle.data.cache``), so a second call with the same inputs and
settings starts in well under a second.
"""

from __future__ import annotations

import dataclasses
import logging
import pathlib
from typing import Any

import numpy as np

from jaxstyle import bvh, retarget
from jaxstyle.data import cache, preprocess, split, synthetic, xia
from jaxstyle.data.labels import ACTIONS, STYLES
from jaxstyle.data.xia import DataError

# Bump when the preprocessing code changes what it produces: old cache entries then miss.
PREPROCESS_VERSION = 4
DATASETS = ("xia", "synthetic")


@dataclasses.dataclass(frozen=True)
class DataSpec:
    """Every setting that decides the preprocessed arrays (and so the cache key)."""

    dataset: str = "xia"
    data_dir: str = ""
    fps: float = 30.0
    window: int = 32
    stride: int = 4
    floor: bool = True           # lowest foot point of each clip at y = 0
    origin: bool = True          # first frame's root at x = z = 0
    facing: bool = True          # first frame facing +z
    placement: str = "window"    # "window": re-place every window at its own first frame; "clip": once per clip
    representation: str = "local"  # "local": joints relative to the root (+ root trajectory); "global"
    val_fraction: float = 0.15
    split_seed: int = 0
    synthetic_contents: int = 6  # synthetic contents per action (each rendered in all 8 styles)
    synthetic_seed: int = 0
    synthetic_fps: float = 60.0

    def __post_init__(self):
        if self.dataset not in DATASETS:
            raise DataError(f"unknown dataset {self.dataset!r}; expected one of {', '.join(DATASETS)}")
        if self.placement not in ("window", "clip"):
            raise DataError(f"data.placement must be 'window' or 'clip', got {self.placement!r}")
        if self.representation not in preprocess.REPRESENTATIONS:
            raise DataError(f"data.representation must be one of {', '.join(preprocess.REPRESENTATIONS)}, "
                            f"got {self.representation!r}")
        if self.window < 2 or self.stride < 1:
            raise DataError(f"data.window must be >= 2 and data.stride >= 1, got {self.window} and {self.stride}")
        if not 0 < self.val_fraction < 1:
            raise DataError(f"data.val_fraction must be between 0 and 1, got {self.val_fraction}")
        if self.fps <= 0:
            raise DataError(f"data.fps must be positive, got {self.fps}")

    @classmethod
    def from_config(cls, config: Any) -> "DataSpec":
        """The spec of a training config (``config.dataset``, ``config.data_dir``, ``config.data.*``)."""
        data = config.data
        fields = {f.name for f in dataclasses.fields(cls)}
        values = {k: data[k] for k in data.keys() if k in fields}
        return cls(dataset=config.dataset, data_dir=str(config.get("data_dir") or ""), **values)


@dataclasses.dataclass
class MotionDataset:
    """Preprocessed windows and clips with labels and the split.

    Window arrays (N windows of T frames, J = 21 joints):
      windows [N, T, J, 3] canonical positions (file units, not standardised),
      mask [N, T], lengths [N], style [N], action [N], window_clip [N], window_start [N].
    Clip arrays (C clips): clip_names, clip_style, clip_action, clip_group (the
      synthetic content id; -1 for real data), clip_is_val, and clip_frames
      (concatenated canonical positions) with clip_offsets [C + 1].
    mean, std [J, 3]: standardisation statistics of the training windows in the
      model's representation (``spec.representation``, see ``normalize``).
    """

    spec: DataSpec
    windows: np.ndarray
    mask: np.ndarray
    lengths: np.ndarray
    style: np.ndarray
    action: np.ndarray
    window_clip: np.ndarray
    window_start: np.ndarray
    clip_names: list[str]
    clip_style: np.ndarray
    clip_action: np.ndarray
    clip_group: np.ndarray
    clip_is_val: np.ndarray
    clip_frames: np.ndarray
    clip_offsets: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    height: float
    key: str
    entry: pathlib.Path
    cache_hit: bool = False

    styles: tuple[str, ...] = STYLES
    actions: tuple[str, ...] = ACTIONS

    @property
    def num_windows(self) -> int:
        return int(self.windows.shape[0])

    @property
    def window_is_val(self) -> np.ndarray:
        return self.clip_is_val[self.window_clip]

    @property
    def train_indices(self) -> np.ndarray:
        return np.flatnonzero(~self.window_is_val)

    @property
    def val_indices(self) -> np.ndarray:
        return np.flatnonzero(self.window_is_val)

    @property
    def train_files(self) -> list[str]:
        return [n for n, v in zip(self.clip_names, self.clip_is_val) if not v]

    @property
    def val_files(self) -> list[str]:
        return [n for n, v in zip(self.clip_names, self.clip_is_val) if v]

    def clip(self, c: int) -> np.ndarray:
        """Canonical positions [T_c, J, 3] of clip c."""
        return self.clip_frames[self.clip_offsets[c]:self.clip_offsets[c + 1]]

    def normalize(self, positions: np.ndarray) -> np.ndarray:
        """Model inputs (same shape) from canonical positions [..., J, 3]: representation, then standardisation."""
        return normalize(positions, self.mean, self.std, self.spec.representation)

    def denormalize(self, values: np.ndarray) -> np.ndarray:
        """Canonical positions [..., J, 3] from model values (the inverse of ``normalize``)."""
        return denormalize(values, self.mean, self.std, self.spec.representation)

    def normalized_windows(self) -> np.ndarray:
        return self.normalize(self.windows)

    def summary(self) -> str:
        """A table of clips and frames per style x action, and the split sizes."""
        return summary_table(self)


def normalize(positions, mean, std, representation: str = "local"):
    """Model inputs from canonical positions [..., J, 3] (NumPy or JAX)."""
    out = (preprocess.to_representation(positions, representation) - mean) / std
    return out.astype(np.float32) if isinstance(out, np.ndarray) else out


def denormalize(values, mean, std, representation: str = "local"):
    """Canonical positions [..., J, 3] from model values (NumPy or JAX)."""
    return preprocess.from_representation(values * std + mean, representation)


def _positions_of(motion: bvh.Motion, spec: DataSpec, name: str) -> np.ndarray:
    world = retarget.model_positions(motion, source=name)
    return preprocess.resample(world, motion.fps, spec.fps)


def load(spec: DataSpec, cache_dir: str | pathlib.Path | None = None) -> MotionDataset:
    """The dataset of a spec, from the cache when an entry exists for exactly these inputs."""
    cache_dir = pathlib.Path(cache_dir) if cache_dir else cache.default_cache_dir()
    if spec.dataset == "xia":
        files = xia.index_files(spec.data_dir)
        inputs = {"files": [(f.name, cache.file_digest(f.path)) for f in files]}
        keyed = dataclasses.replace(spec, data_dir="", synthetic_contents=0, synthetic_seed=0,
                                    synthetic_fps=0.0)
    else:
        inputs = {"synthetic_version": synthetic.VERSION}
        keyed = dataclasses.replace(spec, data_dir="")
    inputs = {**inputs, "spec": dataclasses.asdict(keyed), "version": PREPROCESS_VERSION}
    key = cache.key_of(inputs)
    entry = cache.entry_dir(cache_dir, spec.dataset, key)
    arrays = cache.load(entry)
    hit = arrays is not None
    if not hit:
        logging.info("preprocessing %s into %s", spec.dataset, entry)
        if spec.dataset == "xia":
            clips = [(f.name, f.style_id, f.action_id, -1, _positions_of(bvh.read(f.path), spec, f.name))
                     for f in files]
        else:
            clips = [(c.name, STYLES.index(c.style), ACTIONS.index(c.action), c.content_id,
                      _positions_of(c.motion, spec, c.name))
                     for c in synthetic.generate(spec.synthetic_contents, spec.synthetic_seed,
                                                 spec.synthetic_fps)]
        arrays = build_arrays(clips, spec)
        names = [str(n) for n in arrays["clip_names"]]
        is_val = arrays["clip_is_val"]
        cache.save(entry, arrays, inputs, [n for n, v in zip(names, is_val) if not v],
                   [n for n, v in zip(names, is_val) if v])
    return _from_arrays(spec, arrays, key, entry, hit)


def build_arrays(clips: list[tuple[str, int, int, int, np.ndarray]], spec: DataSpec) -> dict[str, np.ndarray]:
    """All arrays of a dataset from (name, style, action, group, world positions [F, J, 3]) clips."""
    if not clips:
        raise DataError("no clips to build a dataset from")
    names = [c[0] for c in clips]
    styles = np.asarray([c[1] for c in clips], np.int32)
    actions = np.asarray([c[2] for c in clips], np.int32)
    groups = np.asarray([c[3] for c in clips], np.int32)
    short = [n for n, c in zip(names, clips) if c[4].shape[0] < 2]
    if short:
        raise DataError(f"{short[0]}: fewer than 2 frames at {spec.fps} fps; remove the file or lower data.fps")
    group_arg = None if (groups < 0).all() else list(groups)
    is_val = split.stratified_split(list(styles), list(actions), spec.val_fraction, spec.split_seed, group_arg)
    placed = []
    for _, _, _, _, positions in clips:
        placement = preprocess.canonical_placement(positions, floor=spec.floor, origin=spec.origin,
                                                   facing=spec.facing)
        placed.append(placement.apply(positions).astype(np.float32))
    win, lengths, win_clip, starts = [], [], [], []
    for c, positions in enumerate(placed):
        w, n, s = preprocess.windows(positions, spec.window, spec.stride,
                                     per_window_placement=spec.placement == "window"
                                     and (spec.origin or spec.facing))
        win.append(w)
        lengths.append(n)
        starts.append(s)
        win_clip.append(np.full(len(n), c, np.int32))
    windows = np.concatenate(win).astype(np.float32)
    lengths = np.concatenate(lengths)
    win_clip = np.concatenate(win_clip)
    mask = preprocess.length_mask(lengths, spec.window)
    train = ~is_val[win_clip]
    if not train.any():
        raise DataError("the split leaves no training windows; add clips or lower data.val_fraction")
    mean, std = preprocess.standardization(
        preprocess.to_representation(windows[train], spec.representation), mask[train])
    offsets = np.concatenate([[0], np.cumsum([p.shape[0] for p in placed])]).astype(np.int64)
    height = float(np.median([retarget.skeleton_height(p) for p in placed]))
    return {
        "windows": windows, "mask": mask, "lengths": lengths,
        "style": styles[win_clip], "action": actions[win_clip],
        "window_clip": win_clip, "window_start": np.concatenate(starts),
        "clip_names": np.asarray(names), "clip_style": styles, "clip_action": actions,
        "clip_group": groups, "clip_is_val": is_val,
        "clip_frames": np.concatenate(placed), "clip_offsets": offsets,
        "mean": mean, "std": std, "height": np.float64(height),
    }


def _from_arrays(spec: DataSpec, a: dict[str, np.ndarray], key: str, entry: pathlib.Path,
                 hit: bool) -> MotionDataset:
    return MotionDataset(
        spec=spec, windows=a["windows"], mask=a["mask"], lengths=a["lengths"], style=a["style"],
        action=a["action"], window_clip=a["window_clip"], window_start=a["window_start"],
        clip_names=[str(n) for n in a["clip_names"]], clip_style=a["clip_style"],
        clip_action=a["clip_action"], clip_group=a["clip_group"], clip_is_val=a["clip_is_val"],
        clip_frames=a["clip_frames"], clip_offsets=a["clip_offsets"], mean=a["mean"], std=a["std"],
        height=float(a["height"]), key=key, entry=entry, cache_hit=hit)


def summary_table(ds: MotionDataset) -> str:
    """Clips (and frames) per style x action, and the split sizes, as aligned text."""
    width = max(len(s) for s in ds.styles) + 2
    lines = [f"dataset {ds.spec.dataset}" + (" (SYNTHETIC)" if ds.spec.dataset == "synthetic" else "")
             + f": {len(ds.clip_names)} clips, {ds.clip_frames.shape[0]} frames at {ds.spec.fps:g} fps, "
             f"{ds.num_windows} windows of {ds.spec.window} frames (stride {ds.spec.stride})",
             "clips (frames) per style x action:",
             " " * width + "".join(f"{a:>13}" for a in ds.actions) + f"{'total':>13}"]
    frames = np.diff(ds.clip_offsets)
    for s, style in enumerate(ds.styles):
        row = []
        for a in range(len(ds.actions)):
            sel = (ds.clip_style == s) & (ds.clip_action == a)
            row.append(f"{int(sel.sum())} ({int(frames[sel].sum())})" if sel.any() else "-")
        sel = ds.clip_style == s
        row.append(f"{int(sel.sum())} ({int(frames[sel].sum())})")
        lines.append(f"{style:<{width}}" + "".join(f"{x:>13}" for x in row))
    tot = []
    for a in range(len(ds.actions)):
        sel = ds.clip_action == a
        tot.append(f"{int(sel.sum())} ({int(frames[sel].sum())})" if sel.any() else "-")
    tot.append(f"{len(ds.clip_names)} ({int(frames.sum())})")
    lines.append(f"{'total':<{width}}" + "".join(f"{x:>13}" for x in tot))
    missing = [a for i, a in enumerate(ds.actions) if not (ds.clip_action == i).any()]
    if missing:
        lines.append(f"actions with no clips: {', '.join(missing)}")
    val = ds.clip_is_val
    lines.append(f"split (seed {ds.spec.split_seed}, validation fraction {ds.spec.val_fraction:g}): "
                 f"train {int((~val).sum())} clips / {len(ds.train_indices)} windows, "
                 f"validation {int(val.sum())} clips / {len(ds.val_indices)} windows")
    shown = ds.val_files[:12]
    more = len(ds.val_files) - len(shown)
    lines.append("validation clips: " + ", ".join(shown) + (f", ... and {more} more" if more else ""))
    lines.append(f"split files: {ds.entry / 'train.txt'}, {ds.entry / 'val.txt'}")
    return "\n".join(lines)
