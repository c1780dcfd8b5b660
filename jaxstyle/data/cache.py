"""The preprocessing cache: arrays in an npz file keyed by a hash of the inputs and the config.

A cache entry is a folder ``<cache_dir>/<dataset>-<key>/`` holding
``data.npz``, the split as ``train.txt`` and ``val.txt`` (one file name per
line) and ``inputs.json`` (what the key was computed from). The key changes
whenever an input file, a preprocessing field or the preprocessing code
version changes, so a stale entry is never read.
"""

from __future__ import annotations

import hashlib
import json
import os
import pathlib
import tempfile
from typing import Any

import numpy as np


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


def load(entry: pathlib.Path) -> dict[str, np.ndarray] | None:
    """The arrays of a cache entry, or None when there is no complete entry."""
    path = entry / "data.npz"
    if not path.is_file():
        return None
    try:
        with np.load(path, allow_pickle=False) as npz:
            return {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError):
        return None  # a damaged entry is rebuilt


def save(entry: pathlib.Path, arrays: dict[str, np.ndarray], inputs: dict[str, Any],
         train_files: list[str], val_files: list[str]) -> None:
    """Writes a cache entry; the npz is moved into place last, so a crash leaves no half entry."""
    entry.mkdir(parents=True, exist_ok=True)
    (entry / "train.txt").write_text("".join(f + "\n" for f in train_files))
    (entry / "val.txt").write_text("".join(f + "\n" for f in val_files))
    (entry / "inputs.json").write_text(json.dumps(inputs, indent=1, sort_keys=True, default=str))
    fd, tmp = tempfile.mkstemp(dir=entry, suffix=".npz.partial")
    os.close(fd)
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
        os.replace(tmp, entry / "data.npz")
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
