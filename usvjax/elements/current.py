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

A slowly varying current (Fossen 2021, section 10.3): the speed is a first-order
Gauss-Markov process about its mean, ``V_c_dot = -mu (V_c - V_mean) + w``, of stationary
standard deviation sigma and time constant ``1 / mu``, whose one-sided spectrum is::

    S(w) = (2 sigma^2 mu / pi) / (mu^2 + w^2)               (integral over w >= 0: sigma^2)

realised, as the waves and gusts are, as a seeded sum of sinusoids, so that v_c stays a
smooth function of time (no extra state, differentiable, the same under any step size):
``n`` bins equal in ``theta = atan(w / mu)`` over ``[0, atan(20)]`` (each bin then holds
the same variance, ``sigma^2 (2 / pi) d theta``; the band up to ``20 mu`` holds
``(2 / pi) atan(20) = 96.8 %`` of it), one frequency ``w_i = mu tan(theta_i)`` drawn
uniformly in each bin's theta, equal amplitudes ``a_i = sigma sqrt(4 d theta / pi)`` and
phases uniform in [0, 2 pi)::

    V_c(t) = V_mean + sum_i a_i sin(w_i t + phi_i)

along the fixed direction beta_c. The speed is not clipped (Fossen bounds it; for
sigma well below the mean the two agree). The equations of relative motion above assume
``v_c_dot = 0``; for a slowly varying current (``1 / mu`` of minutes against the hull's
seconds) the neglected term ``M_RB R^T v_c_dot`` is small, and it is neglected here.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.validation import integer, real
from usvjax.vec3 import Vec3

__all__ = ["current_velocity", "check_current", "CurrentVariation", "gauss_markov_current",
           "current_at"]  # fmt: skip

#: The realised band, in theta = atan(w / mu): [0, atan(20)].
THETA_MAX = math.atan(20.0)


class CurrentVariation(NamedTuple):
    """A realised Gauss-Markov fluctuation of the current's speed (module docstring).

    Attributes:
        omega: (n,) frequencies [rad/s].
        amplitude: (n,) amplitudes [m/s].
        cos_phase, sin_phase: (n,) cos and sin of the phases.
        direction: (2,) ``(cos beta_c, sin beta_c)``.
    """

    omega: jnp.ndarray
    amplitude: jnp.ndarray
    cos_phase: jnp.ndarray
    sin_phase: jnp.ndarray
    direction: jnp.ndarray


def gauss_markov_current(sigma, time_constant, direction, seed: int, n: int = 50):
    """A seeded realisation of the speed's fluctuation (module docstring).

    Args:
        sigma: the stationary standard deviation [m/s], >= 0.
        time_constant: ``1 / mu`` [s], > 0.
        direction: beta_c, the direction the water flows towards [rad].
        seed: the realisation's seed.
        n: the number of components.
    """
    sigma = real(sigma, "current sigma", nonnegative=True, maximum=5.0)
    mu = 1.0 / real(time_constant, "current time_constant", positive=True, maximum=1e7)
    n = integer(n, "current n (components)", minimum=1, maximum=10_000)
    k_freq, k_phase = jax.random.split(jax.random.PRNGKey(seed))
    d_theta = THETA_MAX / n
    theta = d_theta * (jnp.arange(n) + jax.random.uniform(k_freq, (n,)))
    phase = jax.random.uniform(k_phase, (n,), maxval=2 * jnp.pi)
    amplitude = jnp.full((n,), sigma * math.sqrt(4 * d_theta / math.pi))
    along = jnp.asarray([math.cos(direction), math.sin(direction)])
    return CurrentVariation(mu * jnp.tan(theta), amplitude, jnp.cos(phase), jnp.sin(phase),
                            along)  # fmt: skip


class Current(NamedTuple):
    """A velocity element: the water moves; the hull's ground velocity is its velocity
    through the water plus :meth:`earth_velocity`.

    Attributes:
        velocity: the mean v_c (3,) [m/s].
        variation: None, or its fluctuation (:class:`CurrentVariation`).
    """

    velocity: jnp.ndarray
    variation: CurrentVariation | None = None

    def earth_velocity(self, t) -> Vec3:
        """The current at time ``t`` (:func:`current_at`)."""
        return current_at(self.velocity, self.variation, t)


def current_at(current, variation: CurrentVariation | None, t) -> Vec3:
    """The earth-frame current at time ``t``: the mean ``current`` (3,) plus the
    fluctuation, if any.

    Args:
        current: the mean v_c (3,) [m/s].
        variation: None (a constant current), or its fluctuation.
        t: time [s], a scalar.
    """
    mean = Vec3.of(current)
    if variation is None:
        return mean
    arg = t * variation.omega
    sin_wt = jnp.sin(arg) * variation.cos_phase + jnp.cos(arg) * variation.sin_phase
    dv = jnp.sum(variation.amplitude * sin_wt)
    return Vec3(mean[0] + dv * variation.direction[0], mean[1] + dv * variation.direction[1],
                mean[2])  # fmt: skip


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
        speed: V_c [m/s], in [0, 10] (the strongest tidal streams run at about 5 m/s).
        direction_deg: the direction the water flows towards [deg], finite.
        where: how the error names the values.
    """
    speed = real(speed, f"{where} speed", nonnegative=True, maximum=10.0)
    return speed, math.radians(real(direction_deg, f"{where} direction_deg"))
