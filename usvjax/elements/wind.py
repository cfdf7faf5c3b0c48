"""Wind: a mean wind with gusts, and the force and moment it puts on the hull above water.

Gusts (along the mean direction) follow the NORSOK N-003 wind spectrum (NORSOK N-003,
2007, section 6.3; Fossen 2021, section 10.1.1), for the 10 m mean speed U_0 and
``x = 172 f (U_0 / 10)^-0.75`` at the reference height::

    S(f) = 320 (U_0 / 10)^2 / (1 + x^0.468)^(5 / (3 * 0.468))      [(m/s)^2 / Hz]

realised like the waves (:mod:`usvjax.elements.waves`): ``n`` frequencies, one drawn uniformly
inside each of ``n`` equal bins of ``[f_lo, f_hi]``, amplitudes ``sqrt(2 S(f_i) df)``,
uniform phases, all from the seed; ``V_w(t) = U_0 + sum_i a_i cos(2 pi f_i t + phi_i)``.

Loads (Fossen 2021, section 10.1.2, eqs. (10.8)-(10.12), with his simple coefficient
model ``C_X = -c_x cos(gamma)``, ``C_Y = c_y sin(gamma)``, ``C_N = c_n sin(2 gamma)``):
with ``w = (w_x, w_y)`` the air's velocity relative to the hull in the body frame (the
wind ``R^T v_w`` minus the ship's ground velocity) and ``gamma`` the angle of attack of
the relative wind, the forces ``q C A`` with ``q = rho_a |w|^2 / 2`` are::

    X = (rho_a / 2) c_x A_F |w| w_x,   Y = (rho_a / 2) c_y A_L |w| w_y,
    N = -rho_a c_n A_L L w_x w_y

(smooth in the state: no angle is formed). Defaults: ``c_x = 0.7``, ``c_y = 0.8``,
``c_n = 0.1`` (the middle of Fossen's ranges 0.5-0.9, 0.7-0.95, 0.05-0.2), and windage
areas scaled to the hull's length, ``A_F = 0.02 L^2``, ``A_L = 0.08 L^2`` (a model
ship's superstructure some 0.08 L high; assumed, not measured: give the areas where they
are known).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.validation import integer, real
from usvjax.vec3 import Vec3

__all__ = ["HULL_LENGTHS", "WindParams", "norsok", "wind_components", "wind_speed", "wind_force"]

RHO_AIR = 1.225  # kg/m^3 at 15 C
#: Hull lengths [m] of the presets: CyberShip II (Skjetne, Fossen and Kokotovic 2004),
#: the Otter USV (Fossen 2021; :mod:`usvjax.vessels.otter`).
HULL_LENGTHS = {"cybership2": 1.255, "paper_table1": 1.255, "otter": 2.0}


class WindParams(NamedTuple):
    """A realised wind (arrays, so a sweep can batch them).

    Attributes:
        speed: the mean speed U_0 [m/s].
        direction: (2,) ``(cos beta, sin beta)``, beta the direction it blows towards.
        freq: (n,) gust frequencies [Hz] (empty without gusts).
        amplitude: (n,) gust amplitudes [m/s].
        cos_phase, sin_phase: (n,) of the phases.
        coeff: (3,) ``[rho_a c_x A_F / 2, rho_a c_y A_L / 2, rho_a c_n A_L L]``.
    """

    speed: jnp.ndarray
    direction: jnp.ndarray
    freq: jnp.ndarray
    amplitude: jnp.ndarray
    cos_phase: jnp.ndarray
    sin_phase: jnp.ndarray
    coeff: jnp.ndarray

    def earth_force(self, x) -> Vec3:
        """The load at ``x`` (a plant element, :mod:`usvjax.elements`): the hull's
        heading and ground velocity from the tracking errors."""
        heading = x.ctx.heading(x.ref.eta_d.psi + x.e.psi)
        return wind_force(self, x.t, heading, x.ref.eta_d_dot + x.e_dot)


def norsok(f, u10):
    """The NORSOK N-003 spectrum S(f) of the module docstring [(m/s)^2 / Hz].

    Args:
        f: frequencies [Hz], > 0.
        u10: the mean speed at 10 m [m/s], > 0.
    """
    f = jnp.asarray(f, dtype=float)
    x = 172.0 * f * (u10 / 10.0) ** -0.75
    n = 0.468
    return 320.0 * (u10 / 10.0) ** 2 / (1.0 + x**n) ** (5.0 / (3.0 * n))


def wind_components(
    speed, direction, length, seed: int = 0, gusts: bool = True, n: int = 50,
    band=(0.01, 1.0), c=(0.7, 0.8, 0.1), area_front=None, area_lateral=None,
) -> WindParams:  # fmt: skip
    """A seeded wind acting on a hull of ``length`` (module docstring).

    Args:
        speed: the mean speed U_0 [m/s], >= 0.
        direction: beta, the direction the wind blows towards [rad].
        length: the hull's length L [m], > 0.
        seed: the gusts' seed.
        gusts: add NORSOK gusts (False: a steady wind).
        n: the number of gust components.
        band: ``[f_lo, f_hi]`` [Hz] of the gusts.
        c: ``(c_x, c_y, c_n)``, each >= 0.
        area_front, area_lateral: windage areas A_F, A_L [m^2]; None for 0.02 L^2 and
            0.08 L^2.
    """
    speed = real(speed, "wind speed", nonnegative=True, maximum=100.0)  # > any hurricane
    direction = real(direction, "wind direction")
    length = real(length, "vessel length", positive=True, maximum=500.0)
    n = integer(n, "n (gust components)", minimum=1, maximum=10_000)
    lo, hi = (real(b, "gust band", positive=True) for b in band)
    if not lo < hi:
        raise ValueError(f"gust band must have f_lo < f_hi, got {band!r}")
    cx, cy, cn = (real(v, "wind coefficient", nonnegative=True) for v in c)
    a_f = (0.02 * length**2 if area_front is None
           else real(area_front, "area_front", positive=True, maximum=1e5))  # fmt: skip
    a_l = (0.08 * length**2 if area_lateral is None
           else real(area_lateral, "area_lateral", positive=True, maximum=1e5))  # fmt: skip
    coeff = jnp.asarray(
        [RHO_AIR * cx * a_f / 2, RHO_AIR * cy * a_l / 2, RHO_AIR * cn * a_l * length]
    )
    along = jnp.asarray([math.cos(direction), math.sin(direction)])
    if not gusts or speed == 0.0:
        empty = jnp.zeros((0,))
        return WindParams(jnp.asarray(speed), along, empty, empty, empty, empty, coeff)
    df = (hi - lo) / n
    k_freq, k_phase = jax.random.split(jax.random.PRNGKey(seed))
    freq = lo + df * (jnp.arange(n) + jax.random.uniform(k_freq, (n,)))
    phase = jax.random.uniform(k_phase, (n,), maxval=2 * jnp.pi)
    amplitude = jnp.sqrt(2 * norsok(freq, speed) * df)
    return WindParams(jnp.asarray(speed), along, freq, amplitude, jnp.cos(phase), jnp.sin(phase),
                      coeff)  # fmt: skip


def wind_speed(wind: WindParams, t):
    """V_w(t) [m/s], the mean and the gusts.

    Args:
        wind: the realised wind.
        t: time [s], a scalar or an array.
    """
    arg = 2 * jnp.pi * jnp.asarray(t)[..., None] * wind.freq
    cos_wt = jnp.cos(arg) * wind.cos_phase - jnp.sin(arg) * wind.sin_phase
    return wind.speed + jnp.sum(wind.amplitude * cos_wt, axis=-1)


def wind_force(wind: WindParams, t, heading, eta_dot) -> Vec3:
    """The wind's force and moment on the hull, earth frame (module docstring).

    Args:
        wind: the realised wind.
        t: time [s], a scalar.
        heading: the hull's :class:`~usvjax.vessels.hull.Heading`.
        eta_dot: its earth-frame ground velocity (a Vec3).
    """
    v = wind_speed(wind, t)
    zero = jnp.zeros_like(eta_dot.x)
    air = Vec3(v * wind.direction[0] - eta_dot.x, v * wind.direction[1] - eta_dot.y, zero)
    w = heading.to_body(air)
    # |w| with a floor far below any wind (1e-6 m/s): its derivative stays finite when
    # the ship moves exactly with the air
    size = jnp.sqrt(w.x**2 + w.y**2 + 1e-12)
    body = Vec3(wind.coeff[0] * size * w.x, wind.coeff[1] * size * w.y,
                -wind.coeff[2] * w.x * w.y)  # fmt: skip
    return heading.to_earth(body)
