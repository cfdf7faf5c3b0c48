"""Three-component vectors stored as three separate arrays (structure of arrays).

The hot path of a rollout works on :class:`Vec3` values, never on ``(3,)`` arrays or
3x3 matrices. Why: under ``jax.vmap`` a ``(3,)`` vector becomes a ``(batch, 3)`` array
whose minor axis has length 3, and every 3x3 product a ``(batch, 3, 3)`` batched
``dot_general``; XLA:CPU then runs tiny matrix calls and strided loops. A ``Vec3`` of
scalars becomes three contiguous ``(batch,)`` arrays, and all arithmetic is plain
elementwise loops that vectorise over the batch (``benchmarks/README.md`` has the
measured difference).

``Vec3`` is a NamedTuple, so it is a pytree (``jax.tree_util``, ``jit``, ``vmap``,
``grad`` see three leaves), and ``jnp.asarray(v)`` / ``np.asarray(v)`` stack it back into
an array with the components on the first axis. Arithmetic is componentwise with
another ``Vec3``, a length-3 sequence or array (per-axis gains such as ``K``), or a
scalar.

>>> import jax.numpy as jnp
>>> from usvjax.vec3 import Vec3
>>> v = Vec3(1.0, 2.0, 3.0)
>>> (2.0 * v - jnp.array([1.0, 1.0, 1.0])).tolist()
[1.0, 3.0, 5.0]
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, NamedTuple, Union

import jax.numpy as jnp
from jax.typing import ArrayLike

__all__ = ["Vec3", "Vec3Like", "as_vec3", "to_array"]


def _parts(other):
    if isinstance(other, tuple):
        return other
    shape = getattr(other, "shape", None)
    if shape is not None and len(shape) >= 1 and shape[0] == 3:
        return (other[0], other[1], other[2])
    if isinstance(other, list):
        return tuple(other)
    return (other, other, other)


class Vec3(NamedTuple):
    """A 3-vector as three same-shape arrays (earth ``[x, y, psi]`` or body ``[u, v, r]``)."""

    x: Any
    y: Any
    z: Any

    @classmethod
    def of(cls, value) -> Vec3:
        """Components of a ``Vec3``, a length-3 sequence, or an array with 3 rows.

        Anything else is refused (arithmetic broadcasts a scalar to the three
        components; a constructor that did so would hide a wrongly shaped input).
        """
        if isinstance(value, Vec3):
            return value
        if isinstance(value, tuple):
            if len(value) != 3:
                raise ValueError(f"a Vec3 needs 3 components, got a tuple of {len(value)}")
            return cls(*value)
        arr = jnp.asarray(value)
        if arr.ndim == 0 or arr.shape[0] != 3:
            raise ValueError(
                f"a Vec3 needs 3 components on the first axis, got an array of shape {arr.shape}"
            )
        return cls(arr[0], arr[1], arr[2])

    def map(self, fn, *others) -> Vec3:
        """Apply ``fn`` componentwise: ``fn(self.x, others[0].x, ...)`` and so on."""
        parts = [_parts(o) for o in others]
        return Vec3(*(fn(self[i], *(p[i] for p in parts)) for i in range(3)))

    def __add__(self, other):
        return self.map(lambda a, b: a + b, other)

    def __radd__(self, other):
        return self.map(lambda a, b: b + a, other)

    def __sub__(self, other):
        return self.map(lambda a, b: a - b, other)

    def __rsub__(self, other):
        return self.map(lambda a, b: b - a, other)

    def __mul__(self, other):
        return self.map(lambda a, b: a * b, other)

    def __rmul__(self, other):
        return self.map(lambda a, b: b * a, other)

    def __truediv__(self, other):
        return self.map(lambda a, b: a / b, other)

    def __rtruediv__(self, other):
        return self.map(lambda a, b: b / a, other)

    def __neg__(self):
        return Vec3(-self.x, -self.y, -self.z)

    def __abs__(self):
        return self.map(jnp.abs)

    # Frame-named accessors: eta = [x, y, psi] in the earth frame, V = [u, v, r] in the
    # body frame (docs/design.md section 1). The fields stay x, y, z so one type serves both.
    @property
    def psi(self):
        """The heading, third component of an earth-frame pose."""
        return self.z

    @property
    def u(self):
        """Surge, first component of a body-frame velocity."""
        return self.x

    @property
    def v(self):
        """Sway, second component of a body-frame velocity."""
        return self.y

    @property
    def r(self):
        """Yaw rate, third component of a body-frame velocity."""
        return self.z

    # A Vec3 beside a jax array must use our operators, not the array's.
    __array_priority__ = 100

    def tolist(self) -> list:
        return [float(c) for c in self]


#: What the functions taking a 3-vector accept: a Vec3, or a (3, ...) array or sequence.
Vec3Like = Union[Vec3, ArrayLike, Sequence[Any]]  # noqa: UP007 (a runtime alias, py3.10)


def as_vec3(value: Vec3Like) -> Vec3:
    """``Vec3.of``: accept a ``Vec3``, a sequence of three, or an array with 3 rows."""
    return Vec3.of(value)


def to_array(v: Vec3, axis: int = -1) -> jnp.ndarray:
    """Stack the components into one array, on the last axis by default."""
    return jnp.stack(tuple(v), axis=axis)
