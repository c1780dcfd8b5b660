"""The preprocessing cache: a folder ``<cache_dir>/<dataset>-<key>/`` per hash of inputs and config.

It holds ``clip_frames.npy`` (read memory-mapped), ``arrays.npz`` (labels, window index, split, standardisation),
``train.txt``/``val.txt`` and ``inputs.json`` (what the key was computed from). The key covers every input file,
preprocessing field and the code version, so a stale entry is never read.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import shutil
import tempfile
from typing import Any

import numpy as np

from jaxstyle import atomic

ARRAYS = "arrays.npz"
FRAMES = "clip_frames.npy"
# Written by earlier versions (every window materialised); removed when an entry is rebuilt.
_OLD_FILES = ("data.npz",)


def default_cache_dir() -> pathlib.Path:
    """$JAXSTYLE_CACHE, else ~/.cache/jaxstyle."""
    env = os.environ.get("JAXSTYLE_CACHE")
    if env:
        return pathlib.Path(env)
    return pathlib.Path.home() / ".cache" / "jaxstyle"


def file_digest(path: str | os.PathLike) -> str:
    """SHA-256 of a file's bytes."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def key_of(inputs: dict[str, Any]) -> str:
    """A short stable hash of a JSON-serialisable description of the inputs."""
    text = json.dumps(inputs, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def entry_dir(cache_dir: str | os.PathLike, dataset: str, key: str) -> pathlib.Path:
    return pathlib.Path(cache_dir) / f"{dataset}-{key}"


def load(entry: pathlib.Path) -> tuple[dict[str, np.ndarray], np.ndarray] | None:
    """(small arrays, memory-mapped clip frames) of a cache entry, or None when there is no complete entry."""
    if not (entry / ARRAYS).is_file():
        return None
    try:
        with np.load(entry / ARRAYS, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
        frames = np.asarray(np.load(entry / FRAMES, mmap_mode="r", allow_pickle=False))
    except (OSError, ValueError, EOFError):
        return None  # a damaged entry is rebuilt
    if frames.shape[0] != int(arrays["clip_offsets"][-1]):
        return None
    return arrays, frames


class FrameSink:
    """Clip frames written to a scratch file in the entry folder one clip at a time, never all in memory."""

    def __init__(self, entry: pathlib.Path):
        entry.mkdir(parents=True, exist_ok=True)
        fd, name = tempfile.mkstemp(dir=entry, suffix=".frames.partial")
        self.path = pathlib.Path(name)
        self._file = os.fdopen(fd, "wb")
        self.rows = 0
        self.row_shape: tuple[int, ...] | None = None

    def append(self, frames: np.ndarray) -> None:
        frames = np.ascontiguousarray(frames, np.float32)
        if self.row_shape is None:
            self.row_shape = frames.shape[1:]
        frames.tofile(self._file)
        self.rows += frames.shape[0]

    def frames(self) -> np.ndarray:
        """Everything appended, memory-mapped read-only [rows, ...]."""
        self._file.flush()
        return np.asarray(np.memmap(self.path, np.float32, "r", shape=(self.rows,) + tuple(self.row_shape)))

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()

    def discard(self) -> None:
        self.close()
        if self.path.exists():
            self.path.unlink()


def save(entry: pathlib.Path, arrays: dict[str, np.ndarray], frames: FrameSink, inputs: dict[str, Any],
         train_files: list[str], val_files: list[str]) -> None:
    """Writes a cache entry; ``arrays.npz`` is moved into place last, so a crash leaves no half entry."""
    entry.mkdir(parents=True, exist_ok=True)
    (entry / "train.txt").write_text("".join(f + "\n" for f in train_files))
    (entry / "val.txt").write_text("".join(f + "\n" for f in val_files))
    (entry / "inputs.json").write_text(json.dumps(inputs, indent=1, sort_keys=True, default=str))
    for name in _OLD_FILES:
        if (entry / name).exists():
            (entry / name).unlink()
    frames.close()
    header = {"descr": np.lib.format.dtype_to_descr(np.dtype(np.float32)), "fortran_order": False,
              "shape": (frames.rows,) + tuple(frames.row_shape)}
    with atomic.replacing(entry / FRAMES) as tmp, open(tmp, "wb") as f, open(frames.path, "rb") as raw:
        np.lib.format.write_array_header_1_0(f, header)
        shutil.copyfileobj(raw, f, 1 << 24)
    frames.discard()
    with atomic.replacing(entry / ARRAYS) as tmp, open(tmp, "wb") as f:
        np.savez(f, **arrays)
