"""A folder of your own labelled BVH files (docs/usage.md, "Your own data"): ``labels.csv`` or 100STYLE names.

A ``labels.csv`` may have further columns (ignored). Styles are ordered by name; actions by name for a
``labels.csv``, in STYLE100_KINDS order for 100STYLE names. Every style and action needs two clips (one for
training, one for validation).
"""

from __future__ import annotations

import collections
import csv
import dataclasses
import os
import pathlib
import re

from jaxstyle.data.files import DataError, bvh_paths

LABELS_FILE = "labels.csv"
COLUMNS = ("file", "style", "action")
STYLE100_KINDS: tuple[tuple[str, str], ...] = (
    ("FW", "forward_walk"), ("BW", "backward_walk"), ("FR", "forward_run"), ("BR", "backward_run"),
    ("ID", "idle"), ("SR", "sidestep_run"), ("SW", "sidestep_walk"), ("TR", "transition"))
STYLE100_ACTIONS: tuple[str, ...] = tuple(action for _, action in STYLE100_KINDS)
STYLE100_PATTERN = "<Style>_<FW|BW|FR|BR|ID|SR|SW|TR1-3>.bvh (e.g. Angry_FW.bvh)"
_STYLE100_RE = re.compile(r"^(.+)_(FW|BW|FR|BR|ID|SR|SW|TR[1-3])\.bvh$", re.IGNORECASE)
_EXPECTED = f"BVH files with a {LABELS_FILE} (columns file,style,action) or named {STYLE100_PATTERN}"


@dataclasses.dataclass(frozen=True)
class LabelledFile:
    """One BVH file of the folder and its labels."""

    path: pathlib.Path
    name: str      # relative to the folder, '/' between subfolders
    style: str
    action: str


@dataclasses.dataclass(frozen=True)
class FolderIndex:
    """The labelled files of a folder and its label sets (the orders the dataset's label ids use)."""

    folder: pathlib.Path
    files: list[LabelledFile]
    styles: tuple[str, ...]
    actions: tuple[str, ...]
    source: str    # where the labels came from

    def style_id(self, f: LabelledFile) -> int:
        return self.styles.index(f.style)

    def action_id(self, f: LabelledFile) -> int:
        return self.actions.index(f.action)


def style100_labels(file_name: str) -> tuple[str, str] | None:
    """(style, action) of a 100STYLE file name such as "Angry_TR2.bvh", or None if it is not one."""
    match = _STYLE100_RE.match(os.path.basename(file_name))
    if match is None:
        return None
    kind = match.group(2).upper()[:2]
    return match.group(1), dict(STYLE100_KINDS)[kind]


def index_folder(data_dir: str | os.PathLike) -> FolderIndex:
    """The labelled files of a folder; DataError naming the file or field when a label is unusable."""
    folder, paths = bvh_paths(data_dir, _EXPECTED, recursive=True)
    by_name = {p.relative_to(folder).as_posix(): p for p in paths}
    labels = folder / LABELS_FILE
    if labels.is_file():
        files = read_labels(labels, by_name)
        index = FolderIndex(folder, files, tuple(sorted({f.style for f in files})),
                            tuple(sorted({f.action for f in files})), str(labels))
    else:
        files = []
        for name, path in by_name.items():
            found = style100_labels(name)
            if found is None:
                raise DataError(f"{path}: the name does not follow the 100STYLE pattern {STYLE100_PATTERN}, "
                                f"and {folder} has no {LABELS_FILE}; write one with the columns "
                                "file,style,action to label files of other names")
            files.append(LabelledFile(path, name, *found))
        index = FolderIndex(folder, files, tuple(sorted({f.style for f in files})), STYLE100_ACTIONS,
                            "100STYLE file names")
    check_classes(index)
    return index


def read_labels(path: pathlib.Path, by_name: dict[str, pathlib.Path]) -> list[LabelledFile]:
    """The rows of a labels.csv, checked against the folder's BVH files (`by_name`: relative name -> path)."""
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = list(csv.reader(f))
    except (OSError, UnicodeDecodeError, csv.Error) as e:
        raise DataError(f"{path}: cannot be read as CSV ({e})") from None
    if not rows:
        raise DataError(f"{path}: is empty; the first line must name the columns file,style,action")
    header = [h.strip().lower() for h in rows[0]]
    missing = [c for c in COLUMNS if c not in header]
    if missing:
        raise DataError(f"{path}:1: no column {', '.join(repr(c) for c in missing)}; the first line must name "
                        f"the columns file,style,action (it has: {', '.join(rows[0])})")
    column = {c: header.index(c) for c in COLUMNS}
    seen: dict[str, int] = {}
    files = []
    for line, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue
        if len(row) < len(header):
            raise DataError(f"{path}:{line}: {len(row)} fields, but the header names {len(header)} columns")
        name, style, action = (row[column[c]].strip() for c in COLUMNS)
        for field, value in zip(COLUMNS, (name, style, action)):
            if not value:
                raise DataError(f"{path}:{line}: the {field} field is empty")
        name = name.replace("\\", "/")
        if name not in by_name:
            raise DataError(f"{path}:{line}: unknown file {name!r}: {path.parent} holds no such .bvh file "
                            "(give the path relative to the folder, with its .bvh ending)")
        if name in seen:
            raise DataError(f"{path}:{line}: {name} is labelled twice (first on line {seen[name]})")
        seen[name] = line
        files.append(LabelledFile(by_name[name], name, style, action))
    unlabelled = [n for n in by_name if n not in seen]
    if unlabelled:
        more = f" ({len(unlabelled)} files have none)" if len(unlabelled) > 1 else ""
        raise DataError(f"{by_name[unlabelled[0]]}: has no row in {path}{more}; add a row file,style,action "
                        "for every .bvh file of the folder, or move the file out of it")
    return sorted(files, key=lambda f: f.name)


def check_classes(index: FolderIndex) -> None:
    """DataError unless every style and every action present has at least two clips."""
    for field in ("style", "action"):
        counts = collections.Counter(getattr(f, field) for f in index.files)
        single = sorted(label for label, n in counts.items() if n == 1)
        if single:
            only = next(f for f in index.files if getattr(f, field) == single[0])
            rest = single[1:6] + (["..."] if len(single) > 6 else [])
            others = f" (so do {', '.join(rest)})" if rest else ""
            raise DataError(f"{only.path}: is the only clip of {field} {single[0]!r}{others} (labels from "
                            f"{index.source}); every {field} needs at least two clips, one for training "
                            f"and one for validation: add clips or relabel")
