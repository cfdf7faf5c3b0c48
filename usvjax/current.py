"""A constant, irrotational ocean current and the equations of relative motion.

Fossen 2021 (Handbook of Marine Craft Hydrodynamics and Motion Control, 2nd ed.,
chapter 10, "environmental forces: ocean currents"): for a current that is constant
in the earth frame and irrotational, the manoeuvring model keeps its form in the
relative body velocity ``V_r = V - R(psi)^T v_c``::

    M' V_r_dot + C'(V_r) V_r + D'(V_r) V_r = tau + R^T d          (7) in V_r
    eta_dot = R(psi) V_r + v_c                                    (5) plus the drift

so the current enters through the relative velocity in the Coriolis and damping terms,
not as an added force: a vessel at rest in the water (``V_r = 0``, no force) drifts
with the current. The current's earth-frame velocity is ``v_c = V_c (cos beta_c, sin
beta_c, 0)``, ``beta_c`` the direction it flows towards (x north, y east).
"""

from __future__ import annotations

import math

import jax.numpy as jnp

from usvjax.validation import real
from usvjax.vec3 import Vec3

__all__ = ["current_velocity", "check_current"]


def current_velocity(speed, direction) -> Vec3:
    """The earth-frame current ``v_c = V_c (cos beta_c, sin beta_c, 0)``.

    Args:
        speed: V_c [m/s], >= 0.
        direction: beta_c, the direction the water flows towards [rad].
    """
    speed, direction = jnp.asarray(speed, dtype=float), jnp.asarray(direction, dtype=float)
    return Vec3(speed * jnp.cos(direction), speed * jnp.sin(direction), jnp.zeros_like(speed))


def check_current(speed: float, direction_deg: float, where: str = "current") -> tuple:
    """Validate a current given as a speed and a direction in degrees; ``(V_c, beta_c)``.

    Args:
        speed: V_c [m/s], finite, >= 0.
        direction_deg: the direction the water flows towards [deg], finite.
        where: how the error names the values.
    """
    speed = real(speed, f"{where} speed", nonnegative=True)
    return speed, math.radians(real(direction_deg, f"{where} direction_deg"))
