"""JAX's persistent compilation cache in the user's cache folder: a second run loads what the first compiled.

The folder is ``<cache>/xla`` with ``<cache>`` = $JAXSTYLE_CACHE or ~/.cache/jaxstyle
(the folder of the preprocessing cache). It only holds compiled programs, so it is
safe to delete at any time. ``JAXSTYLE_XLA_CACHE=off`` switches it off (the tests do).
"""

from __future__ import annotations

import os
import pathlib

ENV = "JAXSTYLE_XLA_CACHE"


def folder() -> pathlib.Path:
    """Where the compiled programs go."""
    from jaxstyle.data.cache import default_cache_dir
    return default_cache_dir() / "xla"


def enable() -> pathlib.Path | None:
    """Points JAX's persistent cache at ``folder()``; None (and no cache) when switched off or not writable."""
    if os.environ.get(ENV, "").lower() in ("off", "0", "false", "no"):
        return None
    path = folder()
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # a read-only home: run without the cache rather than fail
    import jax
    jax.config.update("jax_compilation_cache_dir", os.fspath(path))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return path
