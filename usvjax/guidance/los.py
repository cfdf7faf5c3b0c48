"""Line-of-sight guidance: the course that steers onto a straight path (LOS and ILOS).

Fossen 2021 (Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed., chapter
12, lookahead-based steering) and the integral LOS of Borhaug, Pavlov and Pettersen
(2008, IEEE CDC), as in Fossen's MSS toolbox (``ILOSpsi.m``). For a path through ``p_k``
with course ``pi_p`` (the angle of the leg), the along- and cross-track errors of the
position ``p`` are::

    [x_e, y_e] = R(pi_p)^T (p - p_k)

The lookahead-based LOS law steers the course to ``chi_d = pi_p - atan(y_e /
Delta)``, ``Delta > 0`` the lookahead distance. Under a constant sideslip or lateral
current a vessel holding ``chi = chi_d`` settles at a non-zero ``y_e``; integral LOS
adds an integral state ``y_int``::

    chi_d     = pi_p - atan((y_e + kappa y_int) / Delta)
    y_int_dot = Delta y_e / (Delta^2 + (y_e + kappa y_int)^2)

which removes the steady cross-track error (``kappa > 0``). Pure functions of arrays:
``vmap`` and ``grad`` apply.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

__all__ = ["TrackErrors", "track_errors", "los_course", "ilos_course"]


class TrackErrors(NamedTuple):
    """Along-track ``x_e`` and cross-track ``y_e`` errors [m] (module docstring)."""

    along: jnp.ndarray
    cross: jnp.ndarray


def track_errors(x, y, x_k, y_k, pi_p) -> TrackErrors:
    """The position ``(x, y)`` in the path frame at ``(x_k, y_k)``, course ``pi_p``.

    Args:
        x, y: the vessel's position [m] (earth frame).
        x_k, y_k: a point of the straight path [m].
        pi_p: the path's course [rad].
    """
    c, s = jnp.cos(pi_p), jnp.sin(pi_p)
    dx, dy = x - x_k, y - y_k
    return TrackErrors(c * dx + s * dy, -s * dx + c * dy)


def los_course(cross, pi_p, lookahead):
    """Lookahead-based LOS: ``chi_d = pi_p - atan(y_e / Delta)``.

    Args:
        cross: the cross-track error y_e [m].
        pi_p: the path's course [rad].
        lookahead: Delta > 0 [m].
    """
    return pi_p - jnp.arctan(cross / lookahead)


def ilos_course(cross, y_int, pi_p, lookahead, kappa):
    """Integral LOS (Borhaug et al. 2008): ``(chi_d, y_int_dot)``.

    Args:
        cross: the cross-track error y_e [m].
        y_int: the integral state [m].
        pi_p: the path's course [rad].
        lookahead: Delta > 0 [m].
        kappa: the integral gain, > 0 (0 gives plain LOS's course).
    """
    shifted = cross + kappa * y_int
    chi_d = pi_p - jnp.arctan(shifted / lookahead)
    y_int_dot = lookahead * cross / (lookahead**2 + shifted**2)
    return chi_d, y_int_dot
