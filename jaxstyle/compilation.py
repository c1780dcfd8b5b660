"""The persistent XLA compilation cache: compiled programs kept on disk, so the next run skips compiling them.

The cache lives in ``<cache root>/xla`` (the cache root is config.cache_dir,
$JAXSTYLE_CACHE or ~/.cache/jaxstyle); deleting it is always safe. A cache
directory set through JAX itself (JAX_COMPILATION_CACHE_DIR) is left as it is.
"""

from __future__ import annotations

import pathlib

import jax

from jaxstyle.data.cache import default_cache_dir


def use_persistent_cache(cache_root: str | pathlib.Path | None = None) -> pathlib.Path:
    """Turns the cache on in `cache_root`/xla (the default cache root when None); returns the folder in use.

    JAX reads the setting at its first compilation, so the first call of a process decides.
    """
    current = jax.config.jax_compilation_cache_dir
    if current:
        return pathlib.Path(current)
    folder = (pathlib.Path(cache_root) if cache_root else default_cache_dir()) / "xla"
    jax.config.update("jax_compilation_cache_dir", str(folder))
    return folder
