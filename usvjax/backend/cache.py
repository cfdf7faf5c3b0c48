"""JAX's persistent compilation cache, in a per-user folder.

A compiled program is keyed by its HLO, the XLA flags, the compile options, the backend
and the jax/jaxlib versions (``jax._src.cache_key``); on top of that each jax/jaxlib pair
gets a folder of its own, so an upgrade starts a fresh folder and :func:`cache_info` can
show the stale ones, which :func:`clear_cache` removes. A cached program is the program
XLA would compile again: the cache changes no number (``tests/backend/test_cache.py``
runs one program cold and warm and compares the bits).

Where it lives, in order:

1. ``USVJAX_CACHE_DIR``; set to the empty string, it switches the cache off;
2. ``JAX_COMPILATION_CACHE_DIR``, when JAX is already pointed somewhere (the test suite
   does this so that its child processes share one cache);
3. ``$XDG_CACHE_HOME/usvjax`` (default ``~/.cache/usvjax``).

By default JAX also writes the folder's own path into every program's compile options
(the GPU autotuning cache, ``jax_persistent_cache_enable_xla_caches``), and so into every
key: a cache copied or moved to another folder would miss every entry. That cache is
XLA:GPU's, so where no GPU plugin is installed usvjax switches it off
(:func:`xla_caches`), and a folder reads the same wherever it lies.

The command line turns it on for every subcommand (``--no-cache`` turns it off); the
Python API leaves JAX alone unless asked: ``usvjax.enable_compilation_cache()``.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import jax

__all__ = [
    "cache_root", "cache_info", "clear_cache", "enable_compilation_cache", "version_tag",
    "xla_caches",
]  # fmt: skip

#: Every program, however quick to compile: a rollout's helpers (the initial state, the
#: metrics' reductions) compile in well under JAX's default threshold of 1 s each, and
#: together they are a good part of a warm run's time.
_MIN_COMPILE_TIME_S = 0.0


def version_tag() -> str:
    """The folder name of this jax/jaxlib pair's entries, e.g. ``jax-0.10.2-jaxlib-0.10.2``."""
    import jaxlib

    return f"jax-{jax.__version__}-jaxlib-{jaxlib.__version__}"


def xla_caches() -> str:
    """The value for ``jax_persistent_cache_enable_xla_caches``: JAX's default where a GPU
    plugin is installed (its autotuning cache pays there), else ``"none"``, which keeps the
    cache folder's path out of the keys. A choice in the environment stands."""
    import pkgutil

    chosen = os.environ.get("JAX_PERSISTENT_CACHE_ENABLE_XLA_CACHES")
    if chosen is not None:
        return chosen
    try:
        import jax_plugins
    except ImportError:
        return "none"
    gpu = any(m.name.startswith(("xla_cuda", "xla_rocm"))
              for m in pkgutil.iter_modules(jax_plugins.__path__))  # fmt: skip
    return jax.config.jax_persistent_cache_enable_xla_caches if gpu else "none"


def cache_root() -> Path | None:
    """The cache's root folder (every version's folder is inside), or None when off."""
    explicit = os.environ.get("USVJAX_CACHE_DIR")
    if explicit is not None:
        return Path(explicit).expanduser() if explicit.strip() else None
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base).expanduser() / "usvjax"


def _folder() -> Path | None:
    root = cache_root()
    if os.environ.get("USVJAX_CACHE_DIR") is None and os.environ.get("JAX_COMPILATION_CACHE_DIR"):
        return Path(os.environ["JAX_COMPILATION_CACHE_DIR"])
    return None if root is None else root / version_tag()


def enable_compilation_cache(path: str | os.PathLike | None = None) -> Path | None:
    """Turn JAX's persistent compilation cache on for this process.

    Call it before the first compilation (any later one is cached from then on).

    Args:
        path: the folder for this jax/jaxlib pair's entries; default: the per-user
            folder of the module docstring (None there when ``USVJAX_CACHE_DIR=""``).

    Returns:
        The folder in use, or None when the cache stays off.

    >>> import usvjax
    >>> folder = usvjax.enable_compilation_cache()  # doctest: +SKIP
    """
    folder = Path(path) if path is not None else _folder()
    if folder is None:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", _MIN_COMPILE_TIME_S)
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    jax.config.update("jax_persistent_cache_enable_xla_caches", xla_caches())
    return folder


def _size(folder: Path) -> tuple[int, int]:
    files = [p for p in folder.rglob("*") if p.is_file()]
    return len(files), sum(p.stat().st_size for p in files)


def cache_info() -> dict:
    """Where the cache is, and its entries and bytes per jax/jaxlib version.

    Returns:
        ``{"location": root | None, "folder": the folder in use | None, "enabled":
        bool, "current": tag, "versions":
        {tag: {"entries": n, "bytes": n, "stale": bool}}}``; a stale version is one
        this jax/jaxlib never reads.
    """
    root = cache_root()
    folder = _folder()
    info: dict = {"location": None if root is None else str(root),
                  "folder": None if folder is None else str(folder),
                  "enabled": folder is not None, "current": version_tag(),
                  "versions": {}}  # fmt: skip
    if root is not None and root.is_dir():
        for sub in sorted(p for p in root.iterdir() if p.is_dir()):
            entries, size = _size(sub)
            info["versions"][sub.name] = {
                "entries": entries, "bytes": size, "stale": sub.name != version_tag(),
            }  # fmt: skip
    return info


def clear_cache(stale_only: bool = False) -> int:
    """Remove the cache's entries; return how many files went.

    Args:
        stale_only: remove only the folders of other jax/jaxlib versions.
    """
    root = cache_root()
    if root is None or not root.is_dir():
        return 0
    removed = 0
    for sub in (p for p in root.iterdir() if p.is_dir()):
        if stale_only and sub.name == version_tag():
            continue
        removed += _size(sub)[0]
        shutil.rmtree(sub)
    return removed
