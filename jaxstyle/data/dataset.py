"""Datasets of motion windows: the Xia files, a labelled folder of your own, or the embedded synthetic set.

``load(spec)`` returns a ``MotionDataset``, cached (``jaxstyle.data.cache``): memory grows with the clips' frames,
not with windows x window length, since windows are cut on the fly.
"""

from __future__ import annotations

import dataclasses
import logging
import pathlib
from typing import Any, Callable, Iterable, Iterator

import numpy as np

from jaxstyle import bvh, retarget
from jaxstyle.config import LAST_COMMIT_WITH_REMOVED, base_config, record_type
from jaxstyle.data import cache, folder, preprocess, split, synthetic, xia
from jaxstyle.data.files import DataError
from jaxstyle.data.labels import ACTIONS, STYLES

# Bump when the preprocessing code changes what it produces: old cache entries then miss.
PREPROCESS_VERSION = 4
DATASETS = ("xia", "synthetic", "folder")
# Clips whose bone heights differ by more than this factor are taken to be in different units.
MAX_SIZE_RATIO = 2.0
# Windows cut at a time when all of them are needed (standardisation, np.asarray of the windows).
CHUNK = 4096


# The settings earlier versions could change, at the one value they have now: they stay in the cache key so
# that data preprocessed before keeps its key (runs are checked against it), and leave a saved spec.
FIXED_SPEC = {"floor": True, "origin": True, "facing": True, "placement": "window", "representation": "local"}


def _check_spec(self) -> None:
    if self.dataset not in DATASETS:
        raise DataError(f"unknown dataset {self.dataset!r}; expected one of {', '.join(DATASETS)}")
    if self.joint_map and self.dataset != "folder":
        raise DataError(f"data.joint_map is for the dataset 'folder', not {self.dataset!r}")
    if self.window < 2 or self.stride < 1:
        raise DataError(f"data.window must be >= 2 and data.stride >= 1, got {self.window} and {self.stride}")
    if not 0 < self.val_fraction < 1:
        raise DataError(f"data.val_fraction must be between 0 and 1, got {self.val_fraction}")
    if self.fps <= 0:
        raise DataError(f"data.fps must be positive, got {self.fps}")


def _spec_from_config(cls, config: Any) -> "DataSpec":
    """The spec of a training config (``config.dataset``, ``config.data_dir``, ``config.data.*``)."""
    fields = set(cls.__dataclass_fields__)
    values = {k: config.data[k] for k in config.data.keys() if k in fields}
    return cls(dataset=config.dataset, data_dir=str(config.get("data_dir") or ""), **values)


def _spec_from_saved(cls, saved: dict[str, Any], source: str = "dataset.json") -> "DataSpec":
    """The spec a run saved (dataset.json's or a model card's "spec"), written by this or an earlier version."""
    saved = dict(saved)
    for key, kept in FIXED_SPEC.items():
        value = saved.pop(key, kept)
        if value != kept:
            raise DataError(f"{source}: data.{key}={value!r} is a setting this version no longer has (only "
                            f"{kept!r}); the last commit with it is {LAST_COMMIT_WITH_REMOVED}")
    try:
        return cls(**saved)
    except TypeError as e:  # a field this version does not know
        raise DataError(f"{source}: the saved data settings are not ones this version can read ({e})") from None


_BASE = base_config()
DataSpec = record_type("DataSpec", "data", extra=(("dataset", str, _BASE.dataset), ("data_dir", str, _BASE.data_dir)),
                       namespace={"__doc__": "Every setting that decides the preprocessed arrays (and so the cache "
                                             "key): config.data, config.dataset and config.data_dir.",
                                  "__post_init__": _check_spec, "from_config": classmethod(_spec_from_config),
                                  "from_saved": classmethod(_spec_from_saved)})


class WindowView:
    """The windows of a dataset, cut from the clip frames when indexed: ``view[idx]`` is [n, T, J, 3] float32.

    The leading index takes what NumPy takes; further indices apply to the cut windows, as on an array.
    ``np.asarray(view)`` cuts every window (for small datasets only).
    """

    def __init__(self, frames: np.ndarray, first_rows: np.ndarray, lengths: np.ndarray, window: int,
                 shift: np.ndarray | None = None, turn: np.ndarray | None = None):
        self.frames, self.first_rows, self.lengths, self.window = frames, first_rows, lengths, window
        self.shift, self.turn = shift, turn
        self.shape = (len(first_rows), window) + tuple(frames.shape[1:])
        self.dtype = np.dtype(np.float32)
        self.ndim = len(self.shape)

    def __len__(self) -> int:
        return self.shape[0]

    def cut(self, idx: np.ndarray) -> np.ndarray:
        """Windows [len(idx), T, J, 3] of window indices `idx`."""
        idx = np.asarray(idx, np.int64)
        out = preprocess.cut_windows(self.frames, self.first_rows[idx], self.lengths[idx], self.window)
        if self.shift is not None:
            out = preprocess.place_windows(out, self.shift[idx], self.turn[idx])
        return out.astype(np.float32, copy=False)

    def chunks(self, indices: np.ndarray, size: int = CHUNK) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(indices, windows) of `indices` a chunk of `size` at a time."""
        for start in range(0, len(indices), size):
            part = indices[start:start + size]
            yield part, self.cut(part)

    def __getitem__(self, key):
        head, rest = (key[0], key[1:]) if isinstance(key, tuple) else (key, ())
        if head is Ellipsis or head is None or any(k is Ellipsis for k in rest):
            return np.asarray(self)[key]
        if isinstance(head, (int, np.integer)):
            return self.cut(np.asarray([head]))[(0,) + rest]
        if isinstance(head, slice):
            idx = np.arange(*head.indices(len(self)))
        else:
            idx = np.asarray(head)
            if idx.dtype == bool:
                if idx.shape != (len(self),):
                    raise IndexError(f"a boolean index of shape {idx.shape} for {len(self)} windows")
                idx = np.flatnonzero(idx)
        return self.cut(idx)[(slice(None),) + rest]

    def __array__(self, dtype=None, copy=None):
        every = np.arange(len(self))
        out = np.concatenate([w for _, w in self.chunks(every)]) if len(self) else np.zeros(self.shape, np.float32)
        return out if dtype is None else out.astype(dtype)


@dataclasses.dataclass
class MotionDataset:
    """Preprocessed clips, their windows, labels and the split.

    windows [N, T, J, 3]: canonical positions (file units, not standardised; a ``WindowView``), with mask [N, T] and
    per-window lengths, style, action, window_clip, window_start [N]. Per clip (C): names, style, action, group (the
    synthetic content id; -1 for real data), is_val, and clip_frames (concatenated, memory-mapped) with clip_offsets
    [C + 1]. styles, actions: the label names. mean, std [J, 3]: statistics of the training windows in
    the model's representation (see ``normalize``).
    """

    spec: DataSpec
    windows: WindowView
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
        return len(self.window_clip)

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
        return normalize(positions, self.mean, self.std)

    def denormalize(self, values: np.ndarray) -> np.ndarray:
        """Canonical positions [..., J, 3] from model values (the inverse of ``normalize``)."""
        return denormalize(values, self.mean, self.std)

    def motion(self, indices: np.ndarray) -> np.ndarray:
        """Model inputs [n, T, J, 3] of windows `indices` (standardised), cut from the clips."""
        return self.normalize(self.windows[np.asarray(indices)])


def normalize(positions, mean, std):
    """Model inputs from canonical positions [..., J, 3] (NumPy or JAX)."""
    out = (preprocess.to_representation(positions) - mean) / std
    return out.astype(np.float32) if isinstance(out, np.ndarray) else out


def denormalize(values, mean, std):
    """Canonical positions [..., J, 3] from model values (NumPy or JAX)."""
    return preprocess.from_representation(values * std + mean)


# A clip before preprocessing: (name, style id, action id, group, world positions [F, 21, 3] at data.fps).
RawClip = tuple[str, int, int, int, np.ndarray]


@dataclasses.dataclass(frozen=True)
class _Source:
    """What a dataset is made of: the inputs of its cache key, its clips (read on demand) and label names."""

    inputs: dict[str, Any]
    clips: Callable[[], Iterable[RawClip]]
    styles: tuple[str, ...]
    actions: tuple[str, ...]


def _positions_of(motion: bvh.Motion, spec: DataSpec, name: str,
                  joint_map: dict[str, str] | None = None) -> np.ndarray:
    world = retarget.model_positions(motion, joint_map, source=name)
    return preprocess.resample(world, motion.fps, spec.fps)


def _keyed(spec: DataSpec, **cleared) -> dict[str, Any]:
    """The spec fields that enter the cache key (joint_map by its content, in the inputs, not its path)."""
    keyed = {**dataclasses.asdict(dataclasses.replace(spec, data_dir="", **cleared)), **FIXED_SPEC}
    keyed.pop("joint_map")
    return keyed


def _source(spec: DataSpec) -> _Source:
    if spec.dataset == "xia":
        files = xia.index_files(spec.data_dir)
        return _Source(
            {"files": [(f.name, cache.file_digest(f.path)) for f in files],
             "spec": _keyed(spec, synthetic_contents=0, synthetic_seed=0, synthetic_fps=0.0)},
            lambda: ((f.name, f.style_id, f.action_id, -1, _positions_of(bvh.read(f.path), spec, f.name))
                     for f in files), STYLES, ACTIONS)
    if spec.dataset == "folder":
        return _folder_source(spec)
    return _Source(
        {"synthetic_version": synthetic.VERSION, "spec": _keyed(spec)},
        lambda: ((c.name, STYLES.index(c.style), ACTIONS.index(c.action), c.content_id,
                  _positions_of(c.motion, spec, c.name))
                 for c in synthetic.generate(spec.synthetic_contents, spec.synthetic_seed, spec.synthetic_fps)),
        STYLES, ACTIONS)


def _folder_source(spec: DataSpec) -> _Source:
    index = folder.index_folder(spec.data_dir)
    try:
        joint_map = retarget.load_map(spec.joint_map) if spec.joint_map else None
    except retarget.MappingError as e:
        raise DataError(f"data.joint_map: {e}") from None

    def positions(f: folder.LabelledFile) -> np.ndarray:
        try:
            return _positions_of(bvh.read(f.path), spec, str(f.path), joint_map)
        except retarget.MappingError as e:
            raise DataError(f"{e} (for training, give the map as --config.data.joint_map=FILE)") from None

    inputs = {"files": [(f.name, cache.file_digest(f.path), f.style, f.action) for f in index.files],
              "styles": index.styles, "actions": index.actions, "joint_map": joint_map,
              "spec": _keyed(spec, synthetic_contents=0, synthetic_seed=0, synthetic_fps=0.0)}
    return _Source(inputs, lambda: ((f.name, index.style_id(f), index.action_id(f), -1, positions(f))
                                    for f in index.files), index.styles, index.actions)


def load(spec: DataSpec, cache_dir: str | pathlib.Path | None = None) -> MotionDataset:
    """The dataset of a spec, from the cache when an entry exists for exactly these inputs."""
    cache_dir = pathlib.Path(cache_dir) if cache_dir else cache.default_cache_dir()
    source = _source(spec)
    inputs = {**source.inputs, "version": PREPROCESS_VERSION}
    key = cache.key_of(inputs)
    entry = cache.entry_dir(cache_dir, spec.dataset, key)
    stored = cache.load(entry)
    hit = stored is not None
    if not hit:
        logging.info("preprocessing %s into %s", spec.dataset, entry)
        sink = cache.FrameSink(entry)
        try:
            arrays = build_arrays(source.clips(), spec, sink, source.styles, source.actions)
            names = [str(n) for n in arrays["clip_names"]]
            is_val = arrays["clip_is_val"]
            cache.save(entry, arrays, sink, inputs, [n for n, v in zip(names, is_val) if not v],
                       [n for n, v in zip(names, is_val) if v])
        finally:
            sink.discard()
        stored = cache.load(entry)
        if stored is None:
            raise DataError(f"{entry}: the cache entry just written cannot be read back; check the disk")
    return _from_arrays(spec, *stored, key, entry, hit)


def build_arrays(clips: Iterable[RawClip], spec: DataSpec, sink: cache.FrameSink,
                 styles: tuple[str, ...] = STYLES, actions: tuple[str, ...] = ACTIONS) -> dict[str, np.ndarray]:
    """All arrays of a dataset but the clip frames, which go to `sink` one canonically placed clip at a time."""
    names, labels, sizes, heights, lengths = [], [], [], [], []
    for name, style, action, group, positions in clips:
        if positions.shape[0] < 2:
            raise DataError(f"{name}: fewer than 2 frames at {spec.fps} fps; remove the file or lower data.fps")
        placed = preprocess.canonical_placement(positions).apply(positions).astype(np.float32)
        sink.append(placed)
        names.append(name)
        labels.append((style, action, group))
        lengths.append(placed.shape[0])
        heights.append(retarget.skeleton_height(placed))
        sizes.append(retarget.bone_height(placed))
    if not names:
        raise DataError("no clips to build a dataset from")
    _check_sizes(names, sizes)
    clip_style, clip_action, groups = (np.asarray(column, np.int32) for column in zip(*labels))
    group_arg = None if (groups < 0).all() else list(groups)
    is_val = split.stratified_split(list(clip_style), list(clip_action), spec.val_fraction, spec.split_seed,
                                    group_arg)
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    win_clip, starts, win_lengths = preprocess.window_table(np.asarray(lengths), spec.window, spec.stride)
    frames = sink.frames()
    shift, turn = preprocess.window_placements(frames[offsets[win_clip] + starts])
    train = np.flatnonzero(~is_val[win_clip])
    if len(train) == 0:
        raise DataError("the split leaves no training windows; add clips or lower data.val_fraction")
    view = WindowView(frames, offsets[win_clip] + starts, win_lengths, spec.window, shift, turn)
    mean, std = preprocess.streamed_standardization(
        lambda: (preprocess.to_representation(w)[preprocess.length_mask(win_lengths[i], spec.window)]
                 for i, w in view.chunks(train)))
    return {
        "lengths": win_lengths, "style": clip_style[win_clip], "action": clip_action[win_clip],
        "window_clip": win_clip, "window_start": starts,
        "window_shift": shift, "window_turn": turn,
        "clip_names": np.asarray(names), "clip_style": clip_style, "clip_action": clip_action,
        "clip_group": groups, "clip_is_val": is_val, "clip_offsets": offsets,
        "styles": np.asarray(styles), "actions": np.asarray(actions),
        "mean": mean, "std": std, "height": np.float64(np.median(heights)),
    }


def _check_sizes(names: list[str], sizes: list[float]) -> None:
    """DataError when clips differ so much in body size that they must be in different units."""
    small, large = int(np.argmin(sizes)), int(np.argmax(sizes))
    if not sizes[small] > 0 or sizes[large] > MAX_SIZE_RATIO * sizes[small]:
        raise DataError(f"{names[large]} (bone height {sizes[large]:.4g}) and {names[small]} "
                        f"({sizes[small]:.4g}) differ in body size by more than {MAX_SIZE_RATIO:g}x: "
                        "are they in different units? Convert the files to one unit")


def _from_arrays(spec: DataSpec, a: dict[str, np.ndarray], frames: np.ndarray, key: str, entry: pathlib.Path,
                 hit: bool) -> MotionDataset:
    offsets = a["clip_offsets"]
    first_rows = offsets[a["window_clip"]] + a["window_start"]
    view = WindowView(frames, first_rows, a["lengths"], spec.window, a.get("window_shift"), a.get("window_turn"))
    return MotionDataset(
        spec=spec, windows=view, mask=preprocess.length_mask(a["lengths"], spec.window), lengths=a["lengths"],
        style=a["style"], action=a["action"], window_clip=a["window_clip"], window_start=a["window_start"],
        clip_names=[str(n) for n in a["clip_names"]], clip_style=a["clip_style"],
        clip_action=a["clip_action"], clip_group=a["clip_group"], clip_is_val=a["clip_is_val"],
        clip_frames=frames, clip_offsets=offsets, mean=a["mean"], std=a["std"],
        height=float(a["height"]), key=key, entry=entry, cache_hit=hit,
        styles=tuple(str(x) for x in a["styles"]), actions=tuple(str(x) for x in a["actions"]))


def summary_table(ds: MotionDataset) -> str:
    """Clips (and frames) per style x action, and the split sizes, as aligned text."""
    width = max(len(s) for s in ds.styles) + 2
    frames = np.diff(ds.clip_offsets)
    col = max(13, max(len(a) for a in ds.actions) + 2, len(f"{len(frames)} ({int(frames.sum())})") + 2)
    where = f" ({ds.spec.data_dir})" if ds.spec.dataset == "folder" else ""
    lines = [f"dataset {ds.spec.dataset}{where}" + (" (SYNTHETIC)" if ds.spec.dataset == "synthetic" else "")
             + f": {len(ds.clip_names)} clips, {ds.clip_frames.shape[0]} frames at {ds.spec.fps:g} fps, "
             f"{ds.num_windows} windows of {ds.spec.window} frames (stride {ds.spec.stride})",
             "clips (frames) per style x action:",
             " " * width + "".join(f"{a:>{col}}" for a in ds.actions) + f"{'total':>{col}}"]

    def cell(sel, empty="-"):
        return f"{int(sel.sum())} ({int(frames[sel].sum())})" if sel.any() else empty

    for s, style in enumerate((*ds.styles, "total")):
        in_row = ds.clip_style == s if s < len(ds.styles) else np.ones(len(frames), bool)
        row = [cell(in_row & (ds.clip_action == a)) for a in range(len(ds.actions))] + [cell(in_row, "0 (0)")]
        lines.append(f"{style:<{width}}" + "".join(f"{x:>{col}}" for x in row))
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
