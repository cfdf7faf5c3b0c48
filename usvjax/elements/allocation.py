"""Thrust allocation: the commanded tau shared among fixed thrusters, each saturating.

Thruster i at body position (x_i, y_i), pushing along the body angle a_i with a thrust
u_i in [-u_max_i, u_max_i], gives ``tau = B u`` with the configuration matrix (Fossen
2021, section 11.2.2, eq. (11.40))::

    B[:, i] = [cos a_i, sin a_i, x_i sin a_i - y_i cos a_i]

The commanded tau is allocated by the unconstrained least-norm solution
``u = B^+ tau`` (Fossen's (11.45), the Moore-Penrose pseudo-inverse, computed once per
rollout), each thrust clipped to its limit (a smooth clip for gradients, as for
``max_tau``), and the delivered tau is ``B clip(u)``: below every limit it is the
command exactly (B B^+ = I for a configuration that spans X, Y and N, which
:func:`thrusters` checks); above one, the hull gets what the thrusters can give. Clipped
thrusts are not redistributed (no constrained allocation).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from usvjax.elements.actuators import smooth_clip
from usvjax.validation import real
from usvjax.vec3 import Vec3, as_vec3

__all__ = ["Thrusters", "thrusters", "allocated_force"]


class Thrusters(NamedTuple):
    """A thruster layout (arrays, so a sweep could batch limits).

    Attributes:
        B: (3, r) configuration matrix.
        B_pinv: (r, 3) its pseudo-inverse.
        u_max: (r,) thrust limits [N].
        smoothing: None (hard clips), or (r,) widths of smooth ones [N].
    """

    B: jnp.ndarray
    B_pinv: jnp.ndarray
    u_max: jnp.ndarray
    smoothing: jnp.ndarray | None = None

    def deliver(self, tau) -> Vec3:
        """A command element: the force the clipped allocation of ``tau`` gives."""
        return allocated_force(self, tau)[1]

    def shortfall(self, tau) -> Vec3:
        """Per axis 1 where the clipped allocation gives less than ``tau``, else 0 (to
        rounding: B B^+ tau differs from tau in the last bits)."""
        tau = as_vec3(tau)
        given = as_vec3(allocated_force(self, tau)[1])
        return tau.map(lambda a, b: (jnp.abs(b - a) > 1e-6 * (1.0 + jnp.abs(a))).astype(a.dtype),
                       given)  # fmt: skip


def thrusters(layout, smoothing=None) -> Thrusters:
    """A validated layout from ``[(x [m], y [m], angle [rad], u_max [N]), ...]``.

    Args:
        layout: one tuple per thruster; at least three, spanning X, Y and N.
        smoothing: None, or the width of a smooth clip relative to each u_max.
    """
    if not isinstance(layout, (list, tuple)) or len(layout) < 3:
        raise ValueError(f"a thruster layout needs at least three thrusters, got {layout!r}")
    cols, limits = [], []
    for i, t in enumerate(layout):
        if not isinstance(t, (list, tuple)) or len(t) != 4:
            raise ValueError(f"thruster {i} must be (x, y, angle, u_max), got {t!r}")
        x, y, a = (real(v, f"thruster {i} {k}") for v, k in zip(t[:3], "xya", strict=True))
        limits.append(real(t[3], f"thruster {i} u_max", positive=True))
        cols.append([math.cos(a), math.sin(a), x * math.sin(a) - y * math.cos(a)])
    B = np.array(cols).T
    if np.linalg.matrix_rank(B, tol=1e-9) < 3:
        raise ValueError("the thrusters cannot produce every combination of X, Y and N "
                         "(their configuration matrix has rank < 3)")  # fmt: skip
    u_max = jnp.asarray(limits)
    width = None
    if smoothing is not None:
        width = u_max * real(smoothing, "thruster smoothing", positive=True, maximum=1.0)
    return Thrusters(jnp.asarray(B), jnp.asarray(np.linalg.pinv(B)), u_max, width)


def allocated_force(thr: Thrusters, tau) -> tuple[tuple, Vec3]:
    """``(u, tau_delivered)``: the clipped thrusts and the force they give (module docstring).

    Args:
        thr: the layout.
        tau: the commanded body-frame tau (a Vec3).
    """
    tau = as_vec3(tau)
    r = thr.B.shape[1]
    u = []
    for i in range(r):  # per thruster and axis, so a batch stays structure-of-arrays
        ui = thr.B_pinv[i, 0] * tau.x + thr.B_pinv[i, 1] * tau.y + thr.B_pinv[i, 2] * tau.z
        if thr.smoothing is None:
            u.append(jnp.clip(ui, -thr.u_max[i], thr.u_max[i]))
        else:
            u.append(smooth_clip(ui, thr.u_max[i], thr.smoothing[i]))
    axes = [sum(thr.B[j, i] * u[i] for i in range(r)) for j in range(3)]
    return tuple(u), Vec3(*axes)
