"""Data errors and the listing of a data folder's BVH files."""

from __future__ import annotations

import os
import pathlib


class DataError(ValueError):
    """A data folder or file the dataset cannot use; the message says which and what to do."""


def bvh_paths(data_dir: str | os.PathLike, expected: str, recursive: bool = False
              ) -> tuple[pathlib.Path, list[pathlib.Path]]:
    """The folder and its sorted .bvh files (with `recursive`, in subfolders too).

    DataError if the folder is not given, missing, a file or without .bvh files; the message says `expected`.
    """
    if not data_dir:
        raise DataError(f"no data folder given: set --config.data_dir=PATH to a folder of {expected}")
    folder = pathlib.Path(data_dir)
    if not folder.exists():
        raise DataError(f"{folder}: the data folder does not exist; set --config.data_dir to a folder "
                        f"of {expected}")
    if not folder.is_dir():
        raise DataError(f"{folder}: is a file, not a folder; set --config.data_dir to the folder "
                        "that holds the BVH files")
    found = folder.rglob("*") if recursive else folder.iterdir()
    paths = sorted(p for p in found if p.suffix.lower() == ".bvh" and p.is_file())
    if not paths:
        raise DataError(f"{folder}: the folder holds no .bvh files; expected {expected}")
    return folder, paths
