"""Input checks run once at the edge (factories, ``simulate``, the CLI).

Traced values (inside ``jit``/``vmap``) are skipped: traced code stays branch-free and
reports divergence as data instead (see :mod:`usvjax.simulate`).
"""

from __future__ import annotations

import jax
import numpy as np


def _concrete(value):
    """Return ``value`` as a NumPy array, or None if it is a tracer."""
    if isinstance(value, jax.core.Tracer):
        return None
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, jax.errors.TracerArrayConversionError):
        return None


def check_finite(value, name: str) -> None:
    arr = _concrete(value)
    if arr is not None and not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} must be finite, got {arr if arr.size <= 12 else '(array with NaN/inf)'}"
        )


def check_positive(value, name: str) -> None:
    arr = _concrete(value)
    if arr is None:
        return
    check_finite(arr, name)
    if not np.all(arr > 0):
        raise ValueError(f"{name} must be > 0, got {arr if arr.size <= 12 else arr.min()}")


def check_fields_finite(params, prefix: str) -> None:
    """check_finite on every field of a NamedTuple, naming it as ``prefix + field``."""
    for field, value in params._asdict().items():
        check_finite(value, f"{prefix}{field}")
