"""JAX's persistent compilation cache for the command line and :func:`jaximplode.load`.

A coupled run compiles for tens of seconds to minutes on a CPU; the compiled executables
depend only on the shapes, the dtype and the code, so a second start of the same case (or
of any case with the same counts) can read them from disk instead
(``jax_compilation_cache_dir``, see JAX's "Persistent compilation cache" documentation).

Where the cache lives, in order:

1. a directory the user (or a test suite) already configured with
   ``jax.config.update("jax_compilation_cache_dir", ...)``: left as it is;
2. the environment variable ``JAXIMPLODE_CACHE_DIR`` (``off``, ``none``, ``0`` or empty:
   no cache);
3. ``$XDG_CACHE_HOME/jaximplode/jax``, else ``~/.cache/jaximplode/jax``.

Only compiles that take at least :data:`MIN_COMPILE_SECONDS` are stored (unless
``JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS`` is set), so the many tiny host-side helpers
do not fill the folder. The cache is safe to delete at any time.
"""

from __future__ import annotations

import os
import pathlib

__all__ = ["MIN_COMPILE_SECONDS", "cache_dir", "enable_compilation_cache"]

#: compiles shorter than this (s) are not written to the cache (JAX's own default is 1 s)
MIN_COMPILE_SECONDS = 1.0

_OFF = ("", "0", "off", "none", "false", "no")


def cache_dir() -> pathlib.Path | None:
    """The folder the cache would use (None: switched off by ``JAXIMPLODE_CACHE_DIR``)."""
    env = os.environ.get("JAXIMPLODE_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in _OFF else pathlib.Path(env).expanduser()
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "jaximplode" / "jax"


def enable_compilation_cache(path: str | os.PathLike | None = None) -> str | None:
    """Switch JAX's persistent compilation cache on, unless a cache folder is already set.

    `path`: the folder (default :func:`cache_dir`). Returns the folder in use, or None when
    the cache is off. A folder that cannot be created leaves the cache off (a run never
    fails for want of a cache).
    """
    import jax

    current = jax.config.jax_compilation_cache_dir
    if current:
        return current
    folder = pathlib.Path(path).expanduser() if path is not None else cache_dir()
    if folder is None:
        return None
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None
    jax.config.update("jax_compilation_cache_dir", str(folder))
    if "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS" not in os.environ:
        jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_SECONDS)
    return str(folder)
