"""JAX's persistent compilation cache, set up where the package first imports JAX.

Compiled kernels are written to a user cache directory and read back by later processes, so
that a process pays the compile time of a kernel shape once per machine rather than once per
run.  The directory is, in order:

* ``$JAXMRTA_CACHE_DIR`` when set; set and empty, the cache is off;
* ``$XDG_CACHE_HOME/jaxmrta/jax`` when ``XDG_CACHE_HOME`` is set;
* ``~/.cache/jaxmrta/jax``.

``JAXMRTA_NO_CACHE=1`` turns it off too.  A directory chosen beforehand through JAX's own
``jax_compilation_cache_dir`` option (or ``JAX_COMPILATION_CACHE_DIR``) is left as it is.
"""

from __future__ import annotations

import os

#: Compilations faster than this are not written to the cache (JAX's default is 1 s, which
#: leaves out most of the kernels' per-shape compilations).
MIN_COMPILE_TIME_S = 0.0


def cache_dir() -> str | None:
    """The persistent cache directory the environment asks for; ``None`` when it is off."""
    if os.environ.get("JAXMRTA_NO_CACHE", "") not in ("", "0"):
        return None
    if "JAXMRTA_CACHE_DIR" in os.environ:
        return os.environ["JAXMRTA_CACHE_DIR"] or None
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "jaxmrta", "jax")


def configure_jax() -> None:
    """Point JAX's persistent compilation cache at :func:`cache_dir` (once per process)."""
    import jax

    if jax.config.jax_compilation_cache_dir:
        return
    path = cache_dir()
    if path is None:
        return
    try:
        os.makedirs(path, exist_ok=True)
    except OSError:  # an unwritable cache only costs compile time
        return
    jax.config.update("jax_compilation_cache_dir", path)
    jax.config.update("jax_persistent_cache_min_compile_time_secs", MIN_COMPILE_TIME_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
