"""What a vessel is to usvjax: the :class:`Vessel` protocol.

The plant's equation (7), ``M' V_dot + C'(V) V + D'(V) V = tau + R^T d``, and the laws
that use a nominal model (C1's (16), C3/C4's (22)-(23) and the observer (35)) need the
hull only through four products: ``M' w``, ``M'^-1 w``, ``C'(V) w`` and ``D'(V) w``.
A vessel type is a pytree (a ``NamedTuple``, its coefficients leaves) with those four
methods and a ``validate(name)`` that checks its concrete numbers at the edge; the
functions of :mod:`usvjax.vessels.hull` (``mass_times(p, w)`` ...) call them for any vessel
that is not a :class:`~usvjax.vessels.hull.VesselParams`. So a hull with other dynamics is one
file: :mod:`usvjax.vessels.otter_hull` is the Otter with its cross-flow drag.

``D'(V) w`` is a matrix times ``w``, and the loop and the laws apply it to ``w = V``: a
nonlinear force ``f(V)`` that is written as ``-D_f(V) V`` (cross-flow drag, quadratic
damping) joins through ``damping_times``.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

from usvjax.vec3 import Vec3

__all__ = ["Vessel"]


@runtime_checkable
class Vessel(Protocol):
    """A 3-DOF hull (module docstring); every argument and result is a body-frame Vec3."""

    def mass_times(self, w) -> Vec3:
        """``M' w`` (8)."""
        ...

    def mass_solve(self, w) -> Vec3:
        """``M'^-1 w``."""
        ...

    def coriolis_times(self, V, w) -> Vec3:
        """``C'(V) w`` (9)."""
        ...

    def damping_times(self, V, w) -> Vec3:
        """``D'(V) w`` (10)."""
        ...

    def validate(self, name: str):
        """The vessel itself if its concrete numbers are a hull's, else ``ValueError``."""
        ...
