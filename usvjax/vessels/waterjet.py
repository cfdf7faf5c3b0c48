"""The water-jet map (11) and its least-squares inverse.

``tau = [T cos(delta_r), -T sin(delta_r), x_delta_r T sin(delta_r)]``: one thrust T and one
nozzle angle delta_r. The nozzle lever arm x_delta_r is not printed in the paper;
-0.499 m (CyberShip II's main propellers) is the default (docs/design.md section 6).
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.typing import ArrayLike

__all__ = ["X_DELTA_R", "waterjet_force", "waterjet_allocation"]

#: Default nozzle lever arm [m] (not printed in the paper).
X_DELTA_R = -0.499


def waterjet_force(
    thrust: ArrayLike, nozzle_angle: ArrayLike, x_delta_r: float = X_DELTA_R
) -> jnp.ndarray:
    """tau(T, delta_r) of (11), body frame [surge force, sway force, yaw moment].

    Args:
        thrust: T [N].
        nozzle_angle: delta_r [rad].
        x_delta_r: the nozzle's lever arm [m] of (11).
    """
    c, s = jnp.cos(nozzle_angle), jnp.sin(nozzle_angle)
    return jnp.stack([thrust * c, -thrust * s, x_delta_r * thrust * s])


def waterjet_allocation(
    tau: ArrayLike, x_delta_r: float = X_DELTA_R
) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(T, delta_r) whose (11) force is closest to ``tau`` in least squares.

    With a = T cos(delta_r), b = T sin(delta_r) the map is linear, ``[a, -b, x b]``, so
    the least-squares point is ``a = tau_x``, ``b = (x tau_n - tau_y) / (1 + x^2)``; then
    ``T = |(a, b)| >= 0`` and ``delta_r = atan2(b, a)``. Exact (a round trip) whenever
    ``tau`` is reachable, i.e. ``tau_n = -x tau_y``.

    Args:
        tau: the body-frame force [X, Y, N], (3,).
        x_delta_r: the nozzle's lever arm [m] of (11).

    >>> import jax.numpy as jnp
    >>> T, d = waterjet_allocation(waterjet_force(10.0, 0.2))
    >>> round(float(T), 6), round(float(d), 6)
    (10.0, 0.2)
    """
    tau = jnp.asarray(tau)
    a = tau[0]
    b = (x_delta_r * tau[2] - tau[1]) / (1.0 + x_delta_r**2)
    return jnp.hypot(a, b), jnp.arctan2(b, a)
