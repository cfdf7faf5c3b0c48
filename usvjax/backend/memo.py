"""Small numerical results kept beside the compilation cache, keyed by everything that
made them.

A warm process still traces and lowers every program it calls, the compiled program
coming from JAX's persistent cache only after that. For a result that is a few numbers
computed once before a run (the step-size check's closed-loop eigenvalues,
:mod:`usvjax.simulation.stability`), tracing is most of its cost, so the numbers
themselves are kept: :func:`memoized` returns a stored result when one was made from
bitwise the same inputs by the same code, and computes (and stores) it otherwise.

The key is a SHA-256 over the kind of result, the inputs' tree structure, dtypes, shapes
and bytes, the jax/jaxlib versions, the float64 flag, ``XLA_FLAGS`` and the bytes of
every ``.py`` file of the usvjax package, so a changed input, an upgrade or an edited
source file never finds an old result. A result is a JSON file (strict, no code)
written atomically in ``<compilation cache folder>/usvjax-results``; nothing is kept
while JAX's persistent cache is off, and a file that does not read back as expected is
ignored and replaced.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import tempfile
from pathlib import Path

import jax
import numpy as np

__all__ = ["memoized", "results_folder", "source_digest"]


@functools.lru_cache(maxsize=1)
def source_digest() -> str:
    """SHA-256 of the usvjax package's ``.py`` files (paths and bytes), read once."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _compilation_cache_dir() -> str | None:
    return jax.config.jax_compilation_cache_dir


def results_folder() -> Path | None:
    """Where results are kept: beside JAX's persistent cache, or None while it is off."""
    cache = _compilation_cache_dir()
    return None if not cache else Path(cache) / "usvjax-results"


def _key(kind: str, inputs) -> str:
    import jaxlib

    leaves, tree = jax.tree_util.tree_flatten(inputs)
    h = hashlib.sha256()
    for part in (kind, str(tree), jax.__version__, jaxlib.__version__,
                 str(jax.config.jax_enable_x64), os.environ.get("XLA_FLAGS", ""),
                 source_digest()):  # fmt: skip
        h.update(part.encode())
        h.update(b"\0")
    for leaf in leaves:
        a = np.asarray(leaf)
        h.update(f"{a.dtype.str}{a.shape}".encode())
        h.update(np.ascontiguousarray(a).tobytes())
    return h.hexdigest()


def _encode(a: np.ndarray) -> dict:
    a = np.asarray(a)
    if np.iscomplexobj(a):
        return {"dtype": a.dtype.str, "shape": list(a.shape),
                "real": a.real.ravel().tolist(), "imag": a.imag.ravel().tolist()}  # fmt: skip
    return {"dtype": a.dtype.str, "shape": list(a.shape), "real": a.ravel().tolist()}


def _decode(d: dict) -> np.ndarray:
    dtype, shape = np.dtype(d["dtype"]), tuple(d["shape"])
    a = np.asarray(d["real"], dtype=np.float64)
    if "imag" in d:
        a = a + 1j * np.asarray(d["imag"], dtype=np.float64)
    return a.astype(dtype).reshape(shape)


def memoized(kind: str, inputs, compute):
    """``compute()`` (a NumPy array), or the stored result of the same ``kind`` and
    ``inputs`` (module docstring).

    Args:
        kind: names the computation, with its static settings (e.g. the controller).
        inputs: a pytree of the arrays the result depends on.
        compute: a function of no arguments returning the result, a NumPy array.
    """
    folder = results_folder()
    if folder is None:
        return compute()
    key = _key(kind, inputs)
    path = folder / f"{key}.json"
    try:
        stored = json.loads(path.read_text())
        if stored.get("key") == key:
            return _decode(stored["result"])
    except (OSError, ValueError, KeyError, TypeError):
        pass  # absent or unreadable: computed afresh and written over
    result = np.asarray(compute())
    try:
        folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"key": key, "kind": kind, "result": _encode(result)},
                          allow_nan=False)  # fmt: skip
        fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(fd, "w") as f:
            f.write(text)
        os.replace(tmp, path)
    except (OSError, ValueError):
        pass  # a read-only or full disk, or a non-finite result: not kept
    return result
