"""Irregular waves: a JONSWAP (or Pierson-Moskowitz) spectrum realised as a seeded sum of
sinusoids, and the first-order wave-frequency force they put on a small hull.

Spectrum (DNV-RP-C205, section 3.5.5; Fossen 2021, chapter 10): with the peak frequency
``w_p = 2 pi / T_p``::

    S_PM(w) = (5/16) H_s^2 w_p^4 w^-5 exp(-(5/4) (w / w_p)^-4)          (integral H_s^2/16)
    S_J(w)  = (1 - 0.287 ln gamma) S_PM(w) gamma^exp(-(w - w_p)^2 / (2 sigma^2 w_p^2))

``sigma = 0.07`` below the peak and 0.09 above; ``gamma = 1`` is Pierson-Moskowitz and
``gamma = 3.3`` the mean JONSWAP peak. DNV's normalisation is approximate: the integral
is H_s^2/16 within 0.5 % for gamma <= 5 and 1.8 % low at gamma = 7 (tested).
Realisation: ``n`` frequencies, one drawn uniformly inside each of ``n`` equal bins of
``[w_lo, w_hi]`` (random frequencies keep the record from repeating), amplitudes
``a_i = sqrt(2 S(w_i) dw)`` and phases uniform in
``[0, 2 pi)``, all from the seed::

    zeta(t) = sum_i a_i cos(w_i t + phi_i),        variance sum_i a_i^2 / 2 ~ H_s^2 / 16

Loads: for a hull small against the wavelength (CyberShip II is 1.255 m long, model-scale
waves are metres long), the first-order force is the Froude-Krylov force, minus the
incident pressure gradient times the displaced volume ``nabla = m / rho`` (Faltinsen
1990, ch. 3). A component ``zeta = a cos(w t - k x + phi)`` travelling along x has the
pressure ``rho g a e^{kz} cos(w t - k x + phi)``, whose gradient at the origin is
``rho g k a sin(w t + phi)``; so in deep water (``k = w^2 / g``) the force points along
the wave direction ``beta_w`` (the direction the waves travel towards) with amplitude
``m g k_i a_i`` per component, a quarter period ahead of the elevation, and its yaw
moment vanishes in that limit::

    tau_wave(t) = -sum_i m g k_i a_i sin(w_i t + phi_i) (cos beta_w, sin beta_w, 0)  (earth)

evaluated at the vessel's origin (the wave's spatial phase over a path of a few metres is
neglected): ``tau_wave = (m g k / w) d zeta / dt`` for one component. Second-order mean
drift is not modelled.

Ranges (:func:`check_sea`, the one rule of the Python API and the scenario file):
``0 <= H_s <= 30 m``, ``0.1 <= T_p <= 40 s``, ``1 <= gamma <= 10``, ``1 <= n <= 10^4``:
past them the spectrum means nothing (and ``H_s = 1e300`` overflows).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.validation import _concrete, check_finite, integer, real
from usvjax.vec3 import Vec3

__all__ = [
    "WaveParams",
    "check_sea",
    "jonswap",
    "frequency_grid",
    "components",
    "realise",
    "wave_components",
    "wave_elevation",
    "wave_force",
]

G = 9.81


class WaveParams(NamedTuple):
    """A realised sea (arrays, so a sweep can batch sea states).

    Attributes:
        omega: (n,) frequencies [rad/s].
        amplitude: (n,) amplitudes a_i [m].
        cos_phase, sin_phase: (n,) cos and sin of the phases (computed once: the sin and
            cos of ``w_i t`` are then shared by a batch with common frequencies, as for
            d_s (47)).
        force: (n,) force amplitude per component [N], ``m g k_i a_i``.
        direction: (2,) ``(cos beta_w, sin beta_w)``.
    """

    omega: jnp.ndarray
    amplitude: jnp.ndarray
    cos_phase: jnp.ndarray
    sin_phase: jnp.ndarray
    force: jnp.ndarray
    direction: jnp.ndarray

    def earth_force(self, x) -> Vec3:
        """The first-order force at ``x.t`` (a plant element, :mod:`usvjax.elements`)."""
        return wave_force(self, x.t)


def jonswap(omega, hs, tp, gamma=3.3):
    """S(w) of the module docstring [m^2 s / rad].

    Args:
        omega: frequencies [rad/s], > 0.
        hs: significant wave height H_s [m].
        tp: peak period T_p [s].
        gamma: peak enhancement (1: Pierson-Moskowitz).
    """
    omega = jnp.asarray(omega, dtype=float)
    wp = 2 * jnp.pi / tp
    pm = 5.0 / 16.0 * hs**2 * wp**4 * omega**-5 * jnp.exp(-1.25 * (omega / wp) ** -4)
    sigma = jnp.where(omega <= wp, 0.07, 0.09)
    peak = gamma ** jnp.exp(-((omega - wp) ** 2) / (2 * sigma**2 * wp**2))
    return (1 - 0.287 * jnp.log(gamma)) * pm * peak


def wave_components(
    hs, tp, direction, mass, seed: int, gamma=3.3, n: int = 100, band=(0.5, 4.0), where=""
) -> WaveParams:
    """A seeded realisation of the sea (module docstring) acting on a hull of ``mass``.

    Args:
        hs: H_s [m], >= 0 (may be traced: differentiable, batchable).
        tp: T_p [s], > 0.
        direction: beta_w, the direction the waves travel towards [rad].
        mass: the hull's mass m [kg] (the displaced volume is m / rho).
        seed: the realisation's seed (frequencies and phases).
        gamma: peak enhancement, >= 1.
        n: the number of components.
        band: the frequency band ``[w_lo, w_hi]`` as multiples of w_p.
        where: how a refusal names the settings' table (a scenario file's
            ``"[environment.waves] "``).
    """
    n = check_sea(hs, tp, gamma, n, where)
    along = np.asarray([math.cos(direction), math.sin(direction)])
    return _realised(np.asarray(seed), hs, tp, along, mass, gamma, n, tuple(band))


@functools.partial(jax.jit, static_argnames=("n", "band"))
def _realised(seed, hs, tp, along, mass, gamma, n, band):
    # the draws and the spectrum as one program (operation by operation, a sea made at
    # the edge would be some 25 programs, each traced, lowered and compiled)
    return realise(jax.random.PRNGKey(seed), hs, tp, along, mass, gamma, n, band)


#: The physical ranges of the module docstring: ``(low, high)`` per setting.
SEA_RANGES = {"hs": (0.0, 30.0), "tp": (0.1, 40.0), "gamma": (1.0, 10.0)}


def _in_range(value, key: str, where: str):
    lo, hi = SEA_RANGES[key]
    arr = _concrete(value)  # a traced hs (a gradient, a batch) is checked where it is made
    if arr is None:
        return value
    check_finite(arr, f"{where}{key}")
    if not (np.all(arr >= lo) and np.all(arr <= hi)):
        raise ValueError(f"{where}{key} must be in [{lo:g}, {hi:g}], got {value!r}")
    return value


def check_sea(hs, tp, gamma=3.3, n: int = 100, where: str = "") -> int:
    """Check a sea's settings against :data:`SEA_RANGES`; return ``n`` as an int.

    Args:
        hs: H_s [m] (may be traced: then unchecked here).
        tp: T_p [s].
        gamma: peak enhancement.
        n: the number of components.
        where: how the message names the settings' table, e.g. ``"[environment.waves] "``.
    """
    for key, value in (("hs", hs), ("tp", tp), ("gamma", gamma)):
        if key != "hs" and (isinstance(value, bool) or _concrete(value) is None):
            real(value, f"{where}{key}")  # refuses a bool or a non-number, naming it
        _in_range(value, key, where)
    return integer(n, f"{where}n", minimum=1, maximum=10_000)


def frequency_grid(key, tp, n: int, band=(0.5, 4.0)):
    """``(omega (n,), dw)``: one frequency drawn uniformly inside each of ``n`` equal bins
    of ``[band[0] w_p, band[1] w_p]`` (module docstring).

    Args:
        key: the PRNG key of the draws.
        tp: T_p [s] (may be traced).
        n: the number of components (static).
        band: the band as multiples of w_p (static).
    """
    wp = 2 * math.pi / tp
    lo, hi = band[0] * wp, band[1] * wp
    dw = (hi - lo) / n
    return lo + dw * (jnp.arange(n) + jax.random.uniform(key, (n,))), dw


def components(omega, dw, phase, hs, tp, along, mass, gamma=3.3) -> WaveParams:
    """The sea of frequencies ``omega`` (bin width ``dw``) and phases ``phase``: amplitudes
    ``sqrt(2 S(w) dw)`` and Froude-Krylov forces ``m g k a`` (module docstring).

    Args:
        omega: (n,) frequencies [rad/s].
        dw: the bin width [rad/s].
        phase: (n,) phases [rad].
        hs: H_s [m].
        tp: T_p [s].
        along: (2,) ``(cos beta_w, sin beta_w)``.
        mass: the hull's mass [kg].
        gamma: peak enhancement.
    """
    amplitude = jnp.sqrt(2 * jonswap(omega, hs, tp, gamma) * dw)
    k = omega**2 / G
    return WaveParams(omega, amplitude, jnp.cos(phase), jnp.sin(phase), mass * G * k * amplitude,
                      jnp.asarray(along))  # fmt: skip


def realise(key, hs, tp, along, mass, gamma=3.3, n: int = 100, band=(0.5, 4.0)) -> WaveParams:
    """The realisation of :func:`wave_components`, unchecked and traceable in every value
    but ``n`` and ``band``.

    Args:
        key: the PRNG key of the frequencies and phases.
        hs: H_s [m].
        tp: T_p [s].
        along: (2,) ``(cos beta_w, sin beta_w)``.
        mass: the hull's mass [kg].
        gamma: peak enhancement.
        n: the number of components (static).
        band: ``[w_lo, w_hi]`` as multiples of w_p (static).
    """
    k_freq, k_phase = jax.random.split(key)
    omega, dw = frequency_grid(k_freq, tp, n, band)
    phase = jax.random.uniform(k_phase, (n,), maxval=2 * jnp.pi)
    return components(omega, dw, phase, hs, tp, along, mass, gamma)


def wave_elevation(waves: WaveParams, t):
    """zeta(t) at the origin [m].

    Args:
        waves: the realised sea.
        t: time [s], a scalar or an array.
    """
    arg = jnp.asarray(t)[..., None] * waves.omega
    cos_wt = jnp.cos(arg) * waves.cos_phase - jnp.sin(arg) * waves.sin_phase
    return jnp.sum(waves.amplitude * cos_wt, axis=-1)


def wave_force(waves: WaveParams, t) -> Vec3:
    """The first-order wave force ``tau_wave(t)`` of the module docstring (earth frame).

    Args:
        waves: the realised sea.
        t: time [s], a scalar.
    """
    arg = t * waves.omega
    sin_wt = jnp.sin(arg) * waves.cos_phase + jnp.cos(arg) * waves.sin_phase
    # an elementwise product and a sum, not a dot: under vmap a (batch, n) x (batch, n)
    # dot becomes a batched product of tiny matrices, far slower (benchmarks/README.md,
    # "At sea")
    f = -jnp.sum(sin_wt * waves.force)  # the pressure gradient's sign (module docstring)
    return Vec3(f * waves.direction[0], f * waves.direction[1], jnp.zeros_like(f))
