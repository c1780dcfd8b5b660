"""JAX's persistent compilation cache: compiled programs kept on disk, so the next run skips compiling them.

The cache lives in ``<cache root>/xla`` (the cache root is config.cache_dir, $JAXSTYLE_CACHE or ~/.cache/jaxstyle,
the folder of the preprocessing cache). It only holds compiled programs, so deleting it is always safe.
``JAXSTYLE_XLA_CACHE=off`` switches it off (the tests do); a cache folder set through JAX itself
(JAX_COMPILATION_CACHE_DIR) is left as it is.
"""

from __future__ import annotations

import os
import pathlib

ENV = "JAXSTYLE_XLA_CACHE"


def use_persistent_cache(cache_root: str | pathlib.Path | None = None) -> pathlib.Path | None:
    """Turns the cache on in `cache_root`/xla (the default cache root when None); returns the folder in use.

    None (and no cache) when switched off or the folder cannot be made. JAX reads the setting at its first
    compilation, so the first call of a process decides.
    """
    import jax

    from jaxstyle.data.cache import default_cache_dir
    if os.environ.get(ENV, "").lower() in ("off", "0", "false", "no"):
        return None
    current = jax.config.jax_compilation_cache_dir
    if current:
        return pathlib.Path(current)
    folder = (pathlib.Path(cache_root) if cache_root else default_cache_dir()) / "xla"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None  # a read-only home: run without the cache rather than fail
    jax.config.update("jax_compilation_cache_dir", os.fspath(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder
