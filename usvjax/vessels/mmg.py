"""The MMG standard model (Yasukawa and Yoshimura 2015, J. Mar. Sci. Technol. 20:37-52):
a ship with one propeller and one rudder, driven by its shaft speed n [rps] and rudder
angle delta [rad].

Motion at midship (their eq. 4), ``v`` the sway velocity at midship::

    (m + m_x) u_dot - (m + m_y) v r - x_G m r^2          = X_H + X_R + X_P
    (m + m_y) v_dot + (m + m_x) u r + x_G m r_dot         = Y_H + Y_R
    (I_zG + x_G^2 m + J_z) r_dot + x_G m (v_dot + u r)    = N_H + N_R

Hull: ``U = sqrt(u^2 + v^2)``, ``beta = asin(-v / U) = atan2(-v, |u|)``, ``v' = v / U``,
``r' = r L / U``;
``X_H = (1/2) rho L d U^2 (-R'_0 + X'_vv v'^2 + X'_vr v' r' + X'_rr r'^2 + X'_vvvv v'^4)``,
``Y_H`` (``Y'_v v' + Y'_r r' + Y'_vvv v'^3 + Y'_vvr v'^2 r' + Y'_vrr v' r'^2 + Y'_rrr r'^3``)
likewise, ``N_H`` with ``L^2``.

Propeller: ``J = u (1 - w_P) / (n D_P)``, ``K_T = k_0 + k_1 J + k_2 J^2``, ``X_P = (1 -
t_P) rho n^2 D_P^4 K_T``; the wake fraction in manoeuvring, with ``beta_P = beta - x'_P r'``,
``1 - w_P = (1 - w_P0) (1 + (1 - exp(-C_1 |beta_P|)) (C_2 - 1))``, ``C_2`` one value for
``beta_P > 0`` and one below.

Rudder: ``u_R = eps u (1 - w_P) sqrt(eta (1 + kappa (sqrt(1 + 8 K_T / (pi J^2)) - 1))^2
+ 1 - eta)``, ``v_R = U gamma_R beta_R`` with ``beta_R = beta - l'_R r'`` (flow
straightening, ``gamma_R`` one value for ``beta_R < 0`` and one above), ``alpha_R = delta -
atan2(v_R, u_R)``, ``F_N = (1/2) rho A_R f_alpha U_R^2 sin(alpha_R)``; ``X_R = -(1 - t_R) F_N
sin(delta)``, ``Y_R = -(1 + a_H) F_N cos(delta)``, ``N_R = -(x_R + a_H x_H) F_N cos(delta)``
(the hull-rudder interaction a_H, x_H).

Outside the standard model's first quadrant (``n > 0``, ``u > 0``), where a berthing
ship's logs go, four choices of ours, none of the paper's, keep it finite and
signed: the thrust is written ``X_P = (1 - t_P) rho D_P^2 (k_0 (n D_P)^2 + k_1 (n D_P) u_P
+ k_2 u_P^2)`` with ``u_P = u (1 - w_P)`` (the same number for ``n > 0``, finite at ``n =
0``), and the rudder's inflow ``u_R^2 = eps^2 (eta (u_P (1 - kappa) + kappa sqrt(u_P^2 +
8 K_T (n D_P)^2 / pi))^2 + (1 - eta) u_P^2)`` (the same for ``u_P > 0``, finite at the
bollard); astern (``n < 0``) the thrust is ``(1 - t_P) rho n |n| D_P^4 k_astern``, a
constant astern coefficient (a bollard approximation, to be fitted: KVLCC2's default
is half its ``k_0``, a first guess), and the rudder sees no slipstream (``u_R = eps
u_P``), but the screw pushes sideways, ``Y_P = rho n^2 D_P^4 Y'_P``, ``N_P = rho n^2
D_P^4 L N'_P`` (``Y_P_astern``, ``N_P_astern``: constant coefficients, to be fitted, zero
for KVLCC2; a single screw going astern throws its stern to one side, which a berthing
log shows); the resistance ``R'_0`` opposes the motion (its sign follows u's).

Wind, where a log records it (the inputs ``U_A`` [m/s] and ``gamma_A`` [rad], the
relative wind's speed and the direction it comes from, 0 ahead, positive from
starboard): with ``w = -U_A (cos gamma_A, sin gamma_A)`` the air's velocity relative to
the hull, ``X_A = (rho_a / 2) c_x A_F |w| w_x``, ``Y_A = (rho_a / 2) c_y A_L |w| w_y``,
``N_A = -rho_a c_n A_L L w_x w_y`` (Fossen 2021 eqs. (10.8)-(10.12) with his coefficient
model, as :mod:`usvjax.elements.wind`); defaults ``c_x = 0.7``, ``c_y = 0.8``, ``c_n =
0.1``, ``A_F = 0.02 L^2``, ``A_L = 0.08 L^2`` (give a ship's areas where known).

:func:`kvlcc2` is the KVLCC2 model (L = 7 m) with the coefficients of the open-source
shipmmg package's KVLCC2 example, which cites the paper's tables; the wake's drift
correction uses ``C_1 = 2.0``, ``C_2 = 1.6`` (``beta_P > 0``) and ``1.1`` (below), the values
quoted with the paper's KVLCC2 (not checked against the paper here). shipmmg differs in
two places, both shown in ``tests/vessels/test_mmg.py``: its wake fraction is
``w_P0 exp(-4 beta_P^2)``, and it evaluates U and beta at ``v - x_G r`` rather than at the
midship's v (with ``x_G = 0`` and its wake fraction the two agree to rounding).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels import mmg_hull
from usvjax.vessels.mmg_actuators import nonzero, propeller_rudder, speed_and_drift
from usvjax.vessels.mmg_hull import hull_forces

__all__ = [
    "MMGShip",
    "kvlcc2",
    "mmg_forces",
    "mmg_acceleration",
    "MMGForces",
    "MMG_TABLE",
    "MMG_FREE",
]


class MMGShip(NamedTuple):
    """The MMG model's coefficients (module docstring); every field a leaf, so a fit
    (:mod:`usvjax.identification`) may free any of them. Lengths in metres, ``x_P``,
    ``l_R`` non-dimensional (per L), ``x_R``, ``x_H``, ``x_G`` dimensional."""

    L: jnp.ndarray
    d: jnp.ndarray
    x_G: jnp.ndarray
    D_p: jnp.ndarray
    m: jnp.ndarray
    I_zG: jnp.ndarray
    A_R: jnp.ndarray
    eta: jnp.ndarray
    m_x: jnp.ndarray
    m_y: jnp.ndarray
    J_z: jnp.ndarray
    f_alpha: jnp.ndarray
    epsilon: jnp.ndarray
    t_R: jnp.ndarray
    x_R: jnp.ndarray
    a_H: jnp.ndarray
    x_H: jnp.ndarray
    gamma_R_minus: jnp.ndarray
    gamma_R_plus: jnp.ndarray
    l_R: jnp.ndarray
    kappa: jnp.ndarray
    t_P: jnp.ndarray
    w_P0: jnp.ndarray
    x_P: jnp.ndarray
    C_1: jnp.ndarray
    C_2_plus: jnp.ndarray
    C_2_minus: jnp.ndarray
    k_0: jnp.ndarray
    k_1: jnp.ndarray
    k_2: jnp.ndarray
    k_astern: jnp.ndarray
    Y_P_astern: jnp.ndarray
    N_P_astern: jnp.ndarray
    R_0: jnp.ndarray
    X_vv: jnp.ndarray
    X_vr: jnp.ndarray
    X_rr: jnp.ndarray
    X_vvvv: jnp.ndarray
    Y_v: jnp.ndarray
    Y_r: jnp.ndarray
    Y_vvv: jnp.ndarray
    Y_vvr: jnp.ndarray
    Y_vrr: jnp.ndarray
    Y_rrr: jnp.ndarray
    N_v: jnp.ndarray
    N_r: jnp.ndarray
    N_vvv: jnp.ndarray
    N_vvr: jnp.ndarray
    N_vrr: jnp.ndarray
    N_rrr: jnp.ndarray
    rho: jnp.ndarray
    A_F: jnp.ndarray
    A_L: jnp.ndarray
    c_x: jnp.ndarray
    c_y: jnp.ndarray
    c_n: jnp.ndarray
    rho_a: jnp.ndarray

    # the Vessel protocol (usvjax.vessels.base): the ship in the closed loop, driven by a
    # force (usvjax.vessels.mmg_hull)
    def mass_times(self, w) -> Vec3:
        return mmg_hull.mass_times(self, w)

    def mass_solve(self, w) -> Vec3:
        return mmg_hull.mass_solve(self, w)

    def coriolis_times(self, V, w) -> Vec3:
        return mmg_hull.coriolis_times(self, V, w)

    def damping_times(self, V, w) -> Vec3:
        return mmg_hull.damping_times(self, V, w)

    def validate(self, name: str = "vessel") -> MMGShip:
        return mmg_hull.validate(self, name)

    def driven_acceleration(self, nu, u) -> Vec3:
        """``nu_dot`` under the inputs ``u = (n [rps], delta [rad])``, or ``(n, delta,
        U_A, gamma_A)`` with the wind (the open-loop form
        :func:`usvjax.identification.open_loop.replay` integrates)."""
        return mmg_acceleration(self, nu, u[0], u[1], _wind_of(self, u))

    def equation_residual(self, nu, nu_dot, u) -> Vec3:
        """The motion equations' left minus right side at a logged sample (the equation
        error of :mod:`usvjax.identification.fit`)."""
        nu, a = as_vec3(nu), as_vec3(nu_dot)
        f = mmg_forces(self, nu, u[0], u[1])
        w = _wind_of(self, u)
        p = self
        return Vec3(
            (p.m + p.m_x) * a.u - (p.m + p.m_y) * nu.v * nu.r - p.x_G * p.m * nu.r**2 - f.X - w.u,
            (p.m + p.m_y) * a.v + (p.m + p.m_x) * nu.u * nu.r + p.x_G * p.m * a.r - f.Y - w.v,
            (p.I_zG + p.x_G**2 * p.m + p.J_z) * a.r + p.x_G * p.m * (a.v + nu.u * nu.r) - f.N - w.r,
        )


def wind_load(p: MMGShip, U_A, gamma_A) -> Vec3:
    """The wind's force and moment on the hull, body frame, from the relative wind's speed
    ``U_A`` [m/s] and the direction it comes from ``gamma_A`` [rad] (module docstring)."""
    w_x, w_y = -U_A * jnp.cos(gamma_A), -U_A * jnp.sin(gamma_A)
    size = jnp.sqrt(w_x**2 + w_y**2 + 1e-12)  # a floor keeping the derivative finite
    return Vec3(0.5 * p.rho_a * p.c_x * p.A_F * size * w_x,
                0.5 * p.rho_a * p.c_y * p.A_L * size * w_y,
                -p.rho_a * p.c_n * p.A_L * p.L * w_x * w_y)  # fmt: skip


def _wind_of(p: MMGShip, u) -> Vec3 | None:
    # the inputs' length is static: (n, delta) or (n, delta, U_A, gamma_A)
    return wind_load(p, u[2], u[3]) if u.shape[0] >= 4 else None


class MMGForces(NamedTuple):
    """The surge and sway forces and yaw moment about midship, and their parts."""

    X: jnp.ndarray
    Y: jnp.ndarray
    N: jnp.ndarray
    X_H: jnp.ndarray
    X_R: jnp.ndarray
    X_P: jnp.ndarray
    Y_H: jnp.ndarray
    Y_R: jnp.ndarray
    N_H: jnp.ndarray
    N_R: jnp.ndarray
    w_P: jnp.ndarray
    Y_P: jnp.ndarray
    N_P: jnp.ndarray


def mmg_forces(p: MMGShip, nu, n, delta, w_P=None) -> MMGForces:
    """The hull, propeller and rudder forces of the module docstring.

    Args:
        p: the ship.
        nu: ``(u, v, r)`` at midship [m/s, m/s, rad/s].
        n: the propeller's shaft speed [rps], > 0.
        delta: the rudder angle [rad] (positive to starboard turns the ship to starboard).
        w_P: None for the model's wake fraction, or a given one (the comparison with
            shipmmg's, whose wake model differs).
    """
    nu = as_vec3(nu)
    u, v, r = nu.u, nu.v, nu.r
    U, _ = speed_and_drift(u, v)
    U_s = nonzero(U)
    X_H, Y_H, N_H = hull_forces(p, u, U, v / U_s, r * p.L / U_s)
    a = propeller_rudder(p, nu, n, delta, w_P)
    return MMGForces(X_H + a.X_R + a.X_P, Y_H + a.Y_R + a.Y_P, N_H + a.N_R + a.N_P, X_H,
                     a.X_R, a.X_P, Y_H, a.Y_R, N_H, a.N_R, a.w_P, a.Y_P, a.N_P)  # fmt: skip


def mmg_acceleration(p: MMGShip, nu, n, delta, extra: Vec3 | None = None) -> Vec3:
    """``(u_dot, v_dot, r_dot)`` of the midship motion equations (module docstring).

    Args:
        p: the ship.
        nu: ``(u, v, r)`` at midship.
        n, delta: the shaft speed [rps] and the rudder angle [rad].
        extra: a further body-frame load (the wind's), or None.
    """
    nu = as_vec3(nu)
    u, v, r = nu.u, nu.v, nu.r
    f = mmg_forces(p, nu, n, delta)
    if extra is not None:
        f = f._replace(X=f.X + extra.u, Y=f.Y + extra.v, N=f.N + extra.r)
    m11, m22, m23 = p.m + p.m_x, p.m + p.m_y, p.x_G * p.m
    m33 = p.I_zG + p.x_G**2 * p.m + p.J_z
    bx = f.X + (p.m + p.m_y) * v * r + p.x_G * p.m * r**2
    by = f.Y - (p.m + p.m_x) * u * r
    bn = f.N - p.x_G * p.m * u * r
    det = m22 * m33 - m23**2
    v_dot = (m33 * by - m23 * bn) / det
    return Vec3(bx / m11, v_dot, (bn - m23 * v_dot) / m33)


#: shipmmg's KVLCC2 example (L = 7 m), with the wake's drift correction (module docstring)
_KVLCC2 = {
    "L": 7.00, "B": 1.27, "d": 0.46, "x_G": 0.25, "D_p": 0.216, "volume": 3.27,
    "A_R": 0.0539, "H_R": 0.345, "m_x": 0.022, "m_y": 0.223, "J_z": 0.011, "f_alpha": 2.747,
    "epsilon": 1.09, "t_R": 0.387, "x_R": -0.500, "a_H": 0.312, "x_H": -0.464,
    "gamma_R_minus": 0.395, "gamma_R_plus": 0.640, "l_R": -0.710, "kappa": 0.50,
    "t_P": 0.220, "w_P0": 0.40, "x_P": -0.650, "C_1": 2.0, "C_2_plus": 1.6, "C_2_minus": 1.1,
    "k_0": 0.2931, "k_1": -0.2753, "k_2": -0.1385, "k_astern": 0.1466, "R_0": 0.022, "X_vv": -0.040,
    "Y_P_astern": 0.0, "N_P_astern": 0.0,  # astern side force: none fitted for KVLCC2
    "X_vr": 0.002, "X_rr": 0.011, "X_vvvv": 0.771, "Y_v": -0.315, "Y_r": 0.083,
    "Y_vvv": -1.607, "Y_vvr": 0.379, "Y_vrr": -0.391, "Y_rrr": 0.008, "N_v": -0.137,
    "N_r": -0.049, "N_vvv": -0.030, "N_vvr": -0.294, "N_vrr": 0.055, "N_rrr": -0.013,
}  # fmt: skip


#: the wind's coefficients (module docstring); the areas default to 0.02 L^2 and 0.08 L^2
_WINDAGE = {"c_x": 0.7, "c_y": 0.8, "c_n": 0.1, "rho_a": 1.225}

#: The keys :func:`kvlcc2` takes: the table above, the wind's, and ``m`` (instead of
#: ``volume * rho``), ``I_zG`` (instead of ``m (0.25 L)^2``), ``A_F``, ``A_L``.
MMG_TABLE = frozenset(_KVLCC2) | frozenset(_WINDAGE) | {"m", "I_zG", "A_F", "A_L"}
#: The coefficients a fit may free: the fields that are the table's own numbers (the
#: non-dimensional hull, propeller and rudder coefficients), not the ones converted.
MMG_FREE = (frozenset(_KVLCC2) | {"c_x", "c_y", "c_n"}) - {
    "L", "B", "d", "x_G", "D_p", "volume", "A_R", "H_R", "m_x", "m_y", "J_z", "x_R", "x_H",
}  # fmt: skip


def kvlcc2(rho: float = 1025.0, **table: float) -> MMGShip:
    """The KVLCC2 model ship of the module docstring, or another ship of its form:
    mass ``rho * volume`` (or ``m``), ``I_zG = m (0.25 L)^2`` (or ``I_zG``), the added
    masses from their non-dimensional values (per ``(1/2) rho L^2 d``, ``J_z`` per
    ``(1/2) rho L^4 d``), ``x_R``, ``x_H`` from theirs (per L), ``eta = D_p / H_R``.

    Args:
        rho: the water's density [kg/m^3].
        **table: any key of :data:`MMG_TABLE`, before the conversion: a ship's own
            particulars (``L``, ``d``, ``D_p``, ``A_R``, ``m``, ``x_G``) with KVLCC2's
            non-dimensional coefficients is a first model of a similar hull.
    """
    unknown = set(table) - MMG_TABLE
    if unknown:
        raise ValueError(f"unknown MMG coefficient(s) {sorted(unknown)}; known: "
                         f"{sorted(MMG_TABLE)}")  # fmt: skip
    c = dict(_KVLCC2) | _WINDAGE | {k: float(v) for k, v in table.items()
                                    if k not in ("m", "I_zG")}  # fmt: skip
    L, d = c["L"], c["d"]
    c.setdefault("A_F", 0.02 * L**2)
    c.setdefault("A_L", 0.08 * L**2)
    m = float(table["m"]) if "m" in table else rho * c["volume"]
    half = 0.5 * rho * L**2 * d
    I_zG = float(table["I_zG"]) if "I_zG" in table else m * (0.25 * L) ** 2
    c.update(m=m, I_zG=I_zG, m_x=c["m_x"] * half, m_y=c["m_y"] * half,
             J_z=c["J_z"] * half * L**2, x_R=c["x_R"] * L, x_H=c["x_H"] * L,
             eta=c["D_p"] / c["H_R"], rho=rho)  # fmt: skip
    for key in ("volume", "H_R", "B"):
        c.pop(key)
    return MMGShip(**{k: jnp.asarray(float(v)) for k, v in c.items()})
