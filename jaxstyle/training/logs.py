"""Keeps the terminal readable: orbax's per-save INFO lines are dropped, warnings and errors kept."""

from __future__ import annotations

import logging as pylogging

from absl import logging


class _DropLibraryInfo(pylogging.Filter):
    def __init__(self, fragments: tuple[str, ...]):
        super().__init__()
        self.fragments = fragments

    def filter(self, record: pylogging.LogRecord) -> bool:
        if record.levelno >= pylogging.WARNING:
            return True
        return not any(f in record.pathname for f in self.fragments)


def quiet_libraries(fragments: tuple[str, ...] = ("/orbax/",)) -> None:
    """Drops INFO/DEBUG records logged from files whose path contains any of `fragments`."""
    handler = logging.get_absl_handler()
    if not any(isinstance(f, _DropLibraryInfo) for f in handler.filters):
        handler.addFilter(_DropLibraryInfo(fragments))
