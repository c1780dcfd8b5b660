"""The Xia motion style dataset: file names (NAME_PATTERN), labels and the file index."""

from __future__ import annotations

import dataclasses
import os
import pathlib
import re

from jaxstyle.data.files import DataError, bvh_paths
from jaxstyle.data.labels import ACTIONS, STYLES

NAME_PATTERN = "<style>_<content:02d>_<take:03d>.bvh (e.g. angry_13_000.bvh)"
_NAME_RE = re.compile(r"^([a-z]+)_(\d{2})_(\d{3})\.bvh$", re.IGNORECASE)
_CONTENT_RANGES = ((1, 12, "walk"), (13, 15, "run"), (16, 17, "jump"),
                   (18, 21, "punch"), (22, 23, "kick"), (24, 28, "trans"))


def content_action(content: int) -> str:
    """The action of a Xia content index (1-28)."""
    for low, high, action in _CONTENT_RANGES:
        if low <= content <= high:
            return action
    raise ValueError(f"content index {content} is outside 01-28")


def parse_name(file_name: str) -> tuple[str, str, int]:
    """(style, action, take) of a Xia file name, e.g. "old_13_000.bvh" -> ("old", "run", 0)."""
    base = os.path.basename(os.fspath(file_name))
    match = _NAME_RE.match(base)
    if match is None:
        raise DataError(f"{file_name}: the name does not follow the Xia pattern {NAME_PATTERN}")
    style, content, take = match.group(1).lower(), int(match.group(2)), int(match.group(3))
    if style not in STYLES:
        raise DataError(f"{file_name}: unknown style {style!r}; the Xia styles are {', '.join(STYLES)}")
    try:
        action = content_action(content)
    except ValueError:
        raise DataError(f"{file_name}: content index {content:02d} is outside 01-28 "
                        f"(pattern {NAME_PATTERN})") from None
    return style, action, take


@dataclasses.dataclass(frozen=True)
class ClipFile:
    """One Xia file and its labels."""

    path: pathlib.Path
    style: str
    action: str
    take: int

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def style_id(self) -> int:
        return STYLES.index(self.style)

    @property
    def action_id(self) -> int:
        return ACTIONS.index(self.action)


def index_files(data_dir: str | os.PathLike) -> list[ClipFile]:
    """All Xia files of a folder, sorted by name; DataError if it is missing, empty or holds a bad name."""
    _, paths = bvh_paths(data_dir, f"Xia BVH files named {NAME_PATTERN}")
    return [ClipFile(p, *parse_name(str(p))) for p in paths]
