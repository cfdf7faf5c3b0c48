"""The MMG standard model's propeller and rudder (Yasukawa and Yoshimura 2015, eqs.
(9)-(23)): the forces :mod:`usvjax.vessels.mmg` adds to its hull's, and what the
closed-loop element :mod:`usvjax.elements.propeller_rudder` delivers.

Every function takes ``p``, anything holding the coefficients by
:class:`~usvjax.vessels.mmg.MMGShip`'s names (the ship itself, or the element's
:class:`~usvjax.elements.propeller_rudder.PropellerRudder`), so the two share one
arithmetic. The formulas, and the four choices outside the model's first quadrant, are
:mod:`usvjax.vessels.mmg`'s module docstring.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp

from usvjax.vec3 import as_vec3

__all__ = ["speed_and_drift", "wake_fraction", "propeller_thrust", "rudder_inflow",
           "rudder_cross_flow", "rudder_normal_force", "rudder_forces", "propeller_rudder",
           "shaft_speed_for", "ActuatorForces", "nonzero", "propeller_side_force"]  # fmt: skip


def nonzero(x, eps=1e-9):
    """``x`` kept off zero (``eps`` where ``|x| <= eps``), a denominator with no NaN in
    either branch's gradient."""
    return jnp.where(jnp.abs(x) > eps, x, eps)


def speed_and_drift(u, v):
    """``(U, beta)``: the speed ``sqrt(u^2 + v^2)`` and the drift angle ``asin(-v / U)``,
    both with finite derivatives at rest.

    Args:
        u, v: the surge and sway velocities at midship [m/s].
    """
    U2 = u**2 + v**2
    # the speed, with a finite derivative at rest too (a ship starting from rest: sqrt's
    # infinite slope at 0 times a zero tangent would be NaN in every Jacobian column)
    U = jnp.where(U2 > 0, jnp.sqrt(jnp.where(U2 > 0, U2, 1.0)), 0.0)
    # asin(-v / U) as atan2(-v, |u|): the same angle, with a finite slope where u crosses
    # zero (asin's slope at -v/U = +-1 is infinite)
    beta = jnp.where(U2 > 0, jnp.arctan2(-v, jnp.where(U2 > 0, jnp.abs(u), 1.0)), 0.0)
    return U, beta


def wake_fraction(p, beta, rd):
    """``w_P`` in manoeuvring: ``1 - (1 - w_P0) (1 + (1 - exp(-C_1 |beta_P|)) (C_2 - 1))``
    with ``beta_P = beta - x'_P r'``.

    Args:
        p: the coefficients.
        beta: the drift angle [rad].
        rd: the non-dimensional yaw rate ``r' = r L / U``.
    """
    beta_P = beta - p.x_P * rd
    C_2 = jnp.where(beta_P > 0, p.C_2_plus, p.C_2_minus)
    return 1 - (1 - p.w_P0) * (1 + (1 - jnp.exp(-p.C_1 * jnp.abs(beta_P))) * (C_2 - 1))


def propeller_thrust(p, n, u_P):
    """``(X_P, K_T (n D_P)^2)``: the effective thrust at the shaft speed ``n`` [rps] and
    the wake-corrected inflow ``u_P`` [m/s] (without dividing by n; astern ``(1 - t_P)
    rho D_P^4 k_astern n |n|``), and the term the rudder's slipstream reads.

    Args:
        p: the coefficients.
        n: the shaft speed [rps].
        u_P: ``u (1 - w_P)``.
    """
    nD = n * p.D_p
    # K_T (nD)^2 = k_0 (nD)^2 + k_1 (nD) u_P + k_2 u_P^2, J = u_P / (nD), without dividing by n
    KT_nD2 = p.k_0 * nD**2 + p.k_1 * nD * u_P + p.k_2 * u_P**2
    X_P = (1 - p.t_P) * p.rho * p.D_p**2 * jnp.where(
        n >= 0, KT_nD2, -p.k_astern * nD**2)  # fmt: skip
    return X_P, KT_nD2


def rudder_inflow(p, n, u_P, KT_nD2):
    """``u_R``: the rudder's longitudinal inflow in the propeller's slipstream (none
    astern), signed as ``u_P``.

    Args:
        p: the coefficients.
        n: the shaft speed [rps].
        u_P: ``u (1 - w_P)``.
        KT_nD2: :func:`propeller_thrust`'s second value.
    """
    ahead = n > 0
    # u_P sqrt(1 + 8 K_T / (pi J^2)), finite at the bollard; no slipstream astern
    jet = jnp.sqrt(jnp.maximum(u_P**2 + 8 * jnp.where(ahead, KT_nD2, 0.0) / math.pi, 1e-30))
    jet = jnp.where(ahead, jet, jnp.abs(u_P))
    inflow = jnp.where(u_P >= 0, u_P * (1 - p.kappa) + p.kappa * jet, u_P)
    u_R = p.epsilon * jnp.sqrt(p.eta * inflow**2 + (1 - p.eta) * u_P**2 + 1e-30)
    return u_R * jnp.sign(u_P + 1e-30)


def rudder_cross_flow(p, U, beta, rd):
    """``v_R = U gamma_R beta_R``, ``beta_R = beta - l'_R r'``: the flow straightened by
    the hull and propeller.

    Args:
        p: the coefficients.
        U, beta: :func:`speed_and_drift`.
        rd: ``r' = r L / U``.
    """
    beta_R = beta - p.l_R * rd
    return U * jnp.where(beta_R < 0, p.gamma_R_minus, p.gamma_R_plus) * beta_R


def rudder_normal_force(p, u_R, v_R, delta):
    """``F_N = (1/2) rho A_R f_alpha U_R^2 sin(delta - atan2(v_R, u_R))``.

    Args:
        p: the coefficients.
        u_R, v_R: the rudder's inflow (:func:`rudder_inflow`, :func:`rudder_cross_flow`).
        delta: the rudder angle [rad].
    """
    alpha_R = delta - jnp.arctan2(v_R, u_R)
    return 0.5 * p.rho * p.A_R * p.f_alpha * (u_R**2 + v_R**2) * jnp.sin(alpha_R)


def rudder_forces(p, F_N, delta):
    """``(X_R, Y_R, N_R)`` of the normal force ``F_N`` with the hull-rudder interaction:
    ``-(1 - t_R) F_N sin(delta)``, ``-(1 + a_H) F_N cos(delta)``, ``-(x_R + a_H x_H) F_N
    cos(delta)``.

    Args:
        p: the coefficients.
        F_N: :func:`rudder_normal_force`.
        delta: the rudder angle [rad].
    """
    X_R = -(1 - p.t_R) * F_N * jnp.sin(delta)
    Y_R = -(1 + p.a_H) * F_N * jnp.cos(delta)
    N_R = -(p.x_R + p.a_H * p.x_H) * F_N * jnp.cos(delta)
    return X_R, Y_R, N_R


def propeller_side_force(p, n):
    """``(Y_P, N_P)``: the side force and yaw moment of a single screw going astern,
    ``rho n^2 D_P^4 (Y'_P, L N'_P)`` for ``n < 0`` (``Y_P_astern``, ``N_P_astern``),
    zero ahead (:mod:`usvjax.vessels.mmg`'s module docstring: a choice of ours).

    Args:
        p: the coefficients.
        n: the shaft speed [rps].
    """
    scale = jnp.where(n < 0, p.rho * (n * p.D_p) ** 2 * p.D_p**2, 0.0)
    return scale * p.Y_P_astern, scale * p.L * p.N_P_astern


class ActuatorForces(NamedTuple):
    """The propeller's and the rudder's forces about midship, and the wake fraction."""

    X_P: jnp.ndarray
    X_R: jnp.ndarray
    Y_R: jnp.ndarray
    N_R: jnp.ndarray
    w_P: jnp.ndarray
    Y_P: jnp.ndarray
    N_P: jnp.ndarray


def propeller_rudder(p, nu, n, delta, w_P=None) -> ActuatorForces:
    """The propeller and rudder forces at the velocity ``nu`` (at midship, through the
    water), the shaft speed ``n`` [rps] and the rudder angle ``delta`` [rad].

    Args:
        p: the coefficients.
        nu: ``(u, v, r)``.
        n, delta: the inputs.
        w_P: None for the model's wake fraction, or a given one.
    """
    nu = as_vec3(nu)
    U, beta = speed_and_drift(nu.u, nu.v)
    rd = nu.r * p.L / nonzero(U)
    w_P = wake_fraction(p, beta, rd) if w_P is None else w_P
    u_P = nu.u * (1 - w_P)
    X_P, KT_nD2 = propeller_thrust(p, n, u_P)
    u_R = rudder_inflow(p, n, u_P, KT_nD2)
    F_N = rudder_normal_force(p, u_R, rudder_cross_flow(p, U, beta, rd), delta)
    return ActuatorForces(X_P, *rudder_forces(p, F_N, delta), w_P, *propeller_side_force(p, n))


def shaft_speed_for(T, u_P, D, k, k_astern, t_P, rho):
    """The shaft speed n [rps] at which a propeller with ``K_T = k_0 + k_1 J + k_2 J^2``
    gives the effective thrust ``T`` at the inflow ``u_P``: the larger root of the ahead
    quadratic where ``T >= T(0)``, else the astern branch.

    Args:
        T: the effective thrust [N].
        u_P: the wake-corrected inflow [m/s].
        D: the diameter [m].
        k: ``(k_0, k_1, k_2)``.
        k_astern: the astern thrust constant.
        t_P: the thrust deduction.
        rho: the water's density [kg/m^3].
    """
    scale = (1 - t_P) * rho * D**2
    k0, k1, k2 = k
    # k_0 (nD)^2 + k_1 u_P (nD) + (k_2 u_P^2 - T / scale) = 0, for nD >= 0
    c = k2 * u_P**2 - T / scale
    disc = jnp.maximum((k1 * u_P) ** 2 - 4 * k0 * c, 0.0)
    ahead = (-k1 * u_P + _root(disc)) / (2 * k0) / D
    astern = -_root(-T / (scale * k_astern)) / D
    return jnp.where(c <= 0, ahead, astern)


def _root(x):
    # sqrt(max(x, 0)) whose gradient is 0, not NaN, where x <= 0: the branch a jnp.where
    # does not take still meets the chain rule, and sqrt's slope at 0 is infinite
    positive = x > 0
    return jnp.where(positive, jnp.sqrt(jnp.where(positive, x, 1.0)), 0.0)
