"""Thrust allocation: the commanded tau shared among fixed thrusters, each saturating.

Thruster i at body position (x_i, y_i), pushing along the body angle a_i with a thrust
u_i in [u_min_i, u_max_i] (``u_min_i = -u_max_i`` unless given: a propeller pushes less
astern than ahead), gives ``tau = B u`` with the configuration matrix (Fossen 2021,
section 11.2.2, eq. (11.40))::

    B[:, i] = [cos a_i, sin a_i, x_i sin a_i - y_i cos a_i]

The commanded tau is allocated by the unconstrained least-norm solution
``u = B^+ tau`` (Fossen's (11.45), the Moore-Penrose pseudo-inverse, computed once per
rollout), each thrust clipped to its limit (a smooth clip for gradients, as for
``max_tau``), and the delivered tau is ``B clip(u)``: below every limit it is the
command exactly (B B^+ = I for a configuration that spans X, Y and N); above one, the
hull gets what the thrusters can give. Clipped thrusts are not redistributed (no
constrained allocation).

A layout that spans only surge and yaw (the Otter's two fixed propellers) is
*underactuated*: B^+ allocates X and N exactly and gives no sway force, whatever the
command. Trajectory tracking needs a sway force, so the tracking tools refuse such a
layout (:func:`check_tracking`); path following, which commands none, is its mode.
:data:`OTTER_PROPELLERS` is the Otter's: lever arms -+0.395 m, per propeller at most
119.7 N ahead and 66.7 N astern (PythonVehicleSimulator's ``otter.py``: ``k_pos
n_max^2``, ``k_neg n_min^2``, so clipping a thrust is clipping its shaft speed).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from usvjax.elements.actuators import smooth_clip
from usvjax.validation import real
from usvjax.vec3 import Vec3, as_vec3

__all__ = ["Thrusters", "thrusters", "allocated_force", "demanded_thrusts", "force_of",
           "shortfall_of", "check_tracking", "OTTER_PROPELLERS"]  # fmt: skip


class Thrusters(NamedTuple):
    """A thruster layout (arrays, so a sweep could batch limits).

    Attributes:
        B: (3, r) configuration matrix.
        B_pinv: (r, 3) its pseudo-inverse.
        u_max: (r,) thrust limits ahead [N].
        smoothing: None (hard clips), or (r,) widths of smooth ones [N].
        u_min: (r,) thrust limits astern [N] (negative; None: ``-u_max``).
    """

    B: jnp.ndarray
    B_pinv: jnp.ndarray
    u_max: jnp.ndarray
    smoothing: jnp.ndarray | None = None
    u_min: jnp.ndarray | None = None

    @property
    def sway(self) -> bool:
        """Whether the layout gives a sway force (False: underactuated, module docstring);
        read outside the trace, where B is a concrete array."""
        return bool(np.any(np.abs(np.asarray(self.B)[1]) > 1e-12))

    def deliver(self, tau) -> Vec3:
        """A command element: the force the clipped allocation of ``tau`` gives."""
        return allocated_force(self, tau)[1]

    def shortfall(self, tau) -> Vec3:
        """Per axis 1 where the clipped allocation gives less than ``tau``, else 0 (to
        rounding: B B^+ tau differs from tau in the last bits)."""
        tau = as_vec3(tau)
        return shortfall_of(tau, allocated_force(self, tau)[1])


def thrusters(layout, smoothing=None) -> Thrusters:
    """A validated layout from ``[(x [m], y [m], angle [rad], u_max [N][, u_min [N]]), ...]``.

    Args:
        layout: one tuple per thruster; at least two, spanning X, Y and N, or X and N
            with no sway force at all (underactuated, module docstring).
        smoothing: None, or the width of a smooth clip relative to each thruster's range.
    """
    if not isinstance(layout, (list, tuple)) or len(layout) < 2:
        raise ValueError(f"a thruster layout needs at least two thrusters, got {layout!r}")
    cols, limits, lows = [], [], []
    for i, t in enumerate(layout):
        if not isinstance(t, (list, tuple)) or len(t) not in (4, 5):
            raise ValueError(f"thruster {i} must be (x, y, angle, u_max[, u_min]), got {t!r}")
        x, y, a = (real(v, f"thruster {i} {k}") for v, k in zip(t[:3], "xya", strict=True))
        limits.append(real(t[3], f"thruster {i} u_max", positive=True))
        lows.append(-limits[-1] if len(t) == 4 else -real(-t[4], f"thruster {i} -u_min",
                                                            positive=True))  # fmt: skip
        cols.append([math.cos(a), math.sin(a), x * math.sin(a) - y * math.cos(a)])
    B = np.array(cols).T
    rank = np.linalg.matrix_rank(B, tol=1e-9)
    if rank < 3 and not (rank == 2 and np.all(np.abs(B[1]) <= 1e-12)):
        raise ValueError("the thrusters must produce every combination of X, Y and N, or of "
                         "X and N with no sway force (an underactuated layout)")  # fmt: skip
    u_max = jnp.asarray(limits)
    asymmetric = any(lo != -hi for lo, hi in zip(lows, limits, strict=True))
    u_min = jnp.asarray(lows) if asymmetric else None
    width = None
    if smoothing is not None:
        span = (u_max - jnp.asarray(lows)) / 2
        width = span * real(smoothing, "thruster smoothing", positive=True, maximum=1.0)
    return Thrusters(jnp.asarray(B), jnp.asarray(np.linalg.pinv(B)), u_max, width, u_min)


def check_tracking(dist, what: str = "trajectory tracking") -> None:
    """Refuse an underactuated thruster layout for a law that tracks sway.

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
        what: the tool, for the message.
    """
    # any element that allocates the command to a layout (Thrusters, KTPropellers)
    layouts = [el for el in dist.elements if hasattr(el, "sway") and hasattr(el, "deliver")]
    if any(not el.sway for el in layouts):
        raise ValueError(f"{what} needs a sway force, and these thrusters give none (an "
                         "underactuated layout, such as the Otter's two propellers): follow "
                         "a path instead ([guidance])")  # fmt: skip


#: The Otter's two fixed propellers (module docstring): port, starboard.
OTTER_PROPELLERS = (
    (-1.0, -0.395, 0.0, 0.5 * 24.4 * 9.81, -0.5 * 13.6 * 9.81),
    (-1.0, 0.395, 0.0, 0.5 * 24.4 * 9.81, -0.5 * 13.6 * 9.81),
)


def allocated_force(thr: Thrusters, tau) -> tuple[tuple, Vec3]:
    """``(u, tau_delivered)``: the clipped thrusts and the force they give (module docstring).

    Args:
        thr: the layout.
        tau: the commanded body-frame tau (a Vec3).
    """
    u = []
    for i, ui in enumerate(demanded_thrusts(thr.B_pinv, tau)):
        if thr.u_min is None:  # symmetric limits
            lo, hi, mid, half = -thr.u_max[i], thr.u_max[i], 0.0, thr.u_max[i]
        else:  # a clip about the range's middle
            lo, hi = thr.u_min[i], thr.u_max[i]
            mid, half = (hi + lo) / 2, (hi - lo) / 2
        if thr.smoothing is None:
            u.append(jnp.clip(ui, lo, hi))
        elif thr.u_min is None:
            u.append(smooth_clip(ui, half, thr.smoothing[i]))
        else:
            u.append(mid + smooth_clip(ui - mid, half, thr.smoothing[i]))
    return tuple(u), force_of(thr.B, u)


def demanded_thrusts(B_pinv, tau) -> list:
    """``B^+ tau``, the least-norm thrusts of the command ``tau`` (module docstring), one
    per thruster; written per thruster and axis, so a batch stays structure-of-arrays.

    Args:
        B_pinv: (r, 3) the configuration matrix's pseudo-inverse.
        tau: the commanded body-frame tau.
    """
    tau = as_vec3(tau)
    return [B_pinv[i, 0] * tau.x + B_pinv[i, 1] * tau.y + B_pinv[i, 2] * tau.z
            for i in range(B_pinv.shape[0])]  # fmt: skip


def force_of(B, u) -> Vec3:
    """``B u``: the body-frame force and moment of the thrusts ``u`` (a sequence).

    Args:
        B: (3, r) the configuration matrix.
        u: one thrust per thruster [N].
    """
    return Vec3(*(sum(B[j, i] * u[i] for i in range(len(u))) for j in range(3)))


def shortfall_of(tau, given) -> Vec3:
    """Per axis 1 where ``given`` falls short of the command ``tau``, else 0 (to rounding:
    B B^+ tau differs from tau in the last bits).

    Args:
        tau, given: the command and the force the thrusters give (Vec3s).
    """
    return as_vec3(tau).map(
        lambda a, b: (jnp.abs(b - a) > 1e-6 * (1.0 + jnp.abs(a))).astype(a.dtype), as_vec3(given)
    )
