"""Input checks run once at the edge (factories, ``simulate``, ``make_rollout``, the CLI).

Traced values (inside ``jit``/``vmap``) are skipped: traced code stays branch-free and
reports divergence as data instead (see :mod:`usvjax.simulate`). Every check raises
``ValueError`` with one line naming the value and why.
"""

from __future__ import annotations

import math
import numbers

import jax
import jax.numpy as jnp
import numpy as np

#: Largest seed accepted anywhere (``jax.random.PRNGKey`` takes 32-bit seeds portably).
MAX_SEED = 2**31 - 1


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


def check_nonnegative(value, name: str) -> None:
    arr = _concrete(value)
    if arr is None:
        return
    check_finite(arr, name)
    if not np.all(arr >= 0):
        raise ValueError(f"{name} must be >= 0, got {arr if arr.size <= 12 else arr.min()}")


def check_fields_finite(params, prefix: str) -> None:
    """check_finite on every field of a NamedTuple (None: an absent option), naming it as
    ``prefix + field``."""
    for field, value in params._asdict().items():
        if hasattr(value, "_asdict"):  # a nested NamedTuple (a sea's components)
            check_fields_finite(value, f"{prefix}{field}.")
        elif isinstance(value, tuple) and all(hasattr(v, "_asdict") for v in value):
            for i, v in enumerate(value):  # a tuple of elements
                check_fields_finite(v, f"{prefix}{field}[{i}].")
        elif value is not None:
            check_finite(value, f"{prefix}{field}")


def _non_numbers(value) -> bool:
    """True if ``value`` holds a string, bool, None or dict anywhere in its nesting."""
    if isinstance(value, (list, tuple)):
        return any(_non_numbers(v) for v in value)
    return isinstance(value, (str, bool, dict, type(None)))


def as_float_array(value, name: str) -> np.ndarray | jax.Array:
    """``value`` as a finite float array, or a ``ValueError`` naming ``name``.

    Numbers, nested lists of numbers and arrays are accepted; strings, bools, None,
    dicts, ragged lists and numbers beyond float range are not. Tracers pass through
    (validation happens at the edge, on concrete values).
    """
    if isinstance(value, jax.core.Tracer):
        return value
    if _non_numbers(value):
        raise ValueError(f"{name} must be a number or an array of numbers, got {value!r}")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError) as err:
        shown = repr(value) if len(repr(value)) <= 40 else repr(value)[:40] + "..."
        raise ValueError(
            f"{name} must be a number or an array of numbers, got {shown} ({err})"
        ) from None
    check_finite(arr, name)
    return arr


def strongly_typed(tree):
    """``tree`` with every weakly typed leaf (a Python number, ``jnp.asarray(25.0)``)
    made a strongly typed array of the same dtype; tracers and other leaves unchanged.

    A program's cache key holds each argument's weak-type bit: a vessel coefficient
    given as ``jnp.asarray(25.0)`` where the preset has a float64 array would compile
    the rollout again for the same structure.
    """

    def strong(x):
        if isinstance(x, jax.core.Tracer):
            return x
        if isinstance(x, float):
            return jnp.asarray(x, dtype=jnp.result_type(float))
        if isinstance(x, jax.Array) and jax.typeof(x).weak_type and x.dtype.kind == "f":
            return jnp.asarray(x, dtype=x.dtype)
        return x

    return jax.tree_util.tree_map(strong, tree)


def broadcast3(value, name: str):
    """A per-axis value as shape (3,): a scalar is repeated, three values kept, else refused."""
    if isinstance(value, jax.core.Tracer):
        return jax.numpy.broadcast_to(value, (3,))
    arr = as_float_array(value, name)
    if arr.shape not in ((), (1,), (3,)):
        raise ValueError(f"{name} must be one number or three [x, y, psi], got shape {arr.shape}")
    return np.broadcast_to(arr, (3,)).copy()


def real(
    value, name: str, *, positive: bool = False, nonnegative: bool = False, maximum=None
) -> float:
    """``value`` as a finite float; refuses bools, strings, NaN/inf, huge ints, bad signs."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    try:
        out = float(value)
    except OverflowError:
        raise ValueError(f"{name} is too large to be a float: {str(value)[:20]}...") from None
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and not out > 0:
        raise ValueError(f"{name} must be > 0, got {value!r}")
    if nonnegative and not out >= 0:
        raise ValueError(f"{name} must be >= 0, got {value!r}")
    if maximum is not None and out > maximum:
        raise ValueError(f"{name} must be <= {maximum:g}, got {value!r}")
    return out


def integer(value, name: str, *, minimum: int | None = None, maximum: int | None = None) -> int:
    """``value`` as an int within [minimum, maximum]; refuses bools, floats and strings."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer, got {value!r}")
    out = int(value)
    if minimum is not None and out < minimum:
        need = "a positive integer" if minimum == 1 else f">= {minimum}"
        raise ValueError(f"{name} must be {need}, got {out}")
    if maximum is not None and out > maximum:
        shown = str(out) if len(str(out)) <= 24 else f"{str(out)[:20]}... ({len(str(out))} digits)"
        raise ValueError(f"{name} must be <= {maximum}, got {shown}")
    return out


def seed(value, name: str = "seed") -> int:
    """A PRNG seed in [0, MAX_SEED]."""
    return integer(value, name, minimum=0, maximum=MAX_SEED)


def float32_allowed(controller, allow_float32: bool = False) -> None:
    """Refuse float32 (x64 off) for a controller whose float32 results are wrong."""
    if not jax.config.jax_enable_x64 and not controller.float32_ok and not allow_float32:
        raise ValueError(
            f"float32 is refused for {controller.name}: it declares its float32 results "
            "inaccurate (Controller.float32_ok is false); enable jax_enable_x64 "
            "(jax.config.update('jax_enable_x64', True)) or pass allow_float32=True to "
            "accept that"
        )


def dtype_name() -> str:
    """The floating dtype rollouts run in now: ``"float64"`` with x64 on, else ``"float32"``."""
    return "float64" if jax.config.jax_enable_x64 else "float32"
