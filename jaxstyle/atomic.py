"""Files written beside their destination and moved into place, so a failure never leaves a partial file."""

from __future__ import annotations

import contextlib
import os
import uuid
from typing import Iterator


@contextlib.contextmanager
def replacing(path: str | os.PathLike, keep_suffix: bool = False) -> Iterator[str]:
    """Yields an unused scratch path beside `path` (``<path>.<id>.partial``, so that a process killed mid-write
    leaves nothing a folder scan takes for data; with `keep_suffix`, ``path``'s extension follows, for writers
    that pick the format by it) for the block to write; moves it onto `path` when the block ends, or removes it
    when the block raises (`path` is then left as it was)."""
    path = os.fspath(path)
    tmp = f"{path}.{uuid.uuid4().hex[:12]}.partial" + (os.path.splitext(path)[1] if keep_suffix else "")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
