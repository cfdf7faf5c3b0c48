"""The MMG ship's hull (Yasukawa and Yoshimura 2015, eqs. (4)-(8)), and the ship as a
vessel of the closed loop (:class:`~usvjax.vessels.base.Vessel`).

The motion equations at midship (:mod:`usvjax.vessels.mmg`) are ``M nu_dot + C(nu) nu +
D(nu) nu = tau`` with ``tau`` what the actuators give (the propeller and rudder element
:mod:`usvjax.elements.propeller_rudder`, or a force directly) and::

    M = [[m + m_x, 0, 0], [0, m + m_y, x_G m], [0, x_G m, I_zG + x_G^2 m + J_z]]
    C(nu) w = (-(m + m_y) v w_r - x_G m r w_r, (m + m_x) u w_r, x_G m u w_r)
    D(nu) nu = -(X_H, Y_H, N_H)

C holds eq. (4)'s terms only: the Munk moment ``(m_y - m_x) u v`` of a skew-symmetric
C is in the hull's ``N'_v``. The hull's forces are not linear in a second argument, and
the loop applies D only to ``w = nu`` (:mod:`usvjax.vessels.base`), so ``D(nu) w`` is
the rank-one ``-F_H(nu) (nu . w) / (nu . nu)``, ``-F_H`` itself at ``w = nu``.

The controllers' laws need a 3-DOF model of CyberShip II's form; :func:`linear_model`
gives the MMG ship's at a forward speed (its added masses, and its hull's linear
derivatives there).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from usvjax.validation import check_fields_finite
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import make_vessel
from usvjax.vessels.mmg_actuators import nonzero, speed_and_drift

__all__ = ["hull_forces", "hull_force", "mass_times", "mass_solve", "coriolis_times",
           "damping_times", "validate", "linear_model"]  # fmt: skip


def hull_forces(p, u, U, vd, rd):
    """``(X_H, Y_H, N_H)`` of :mod:`usvjax.vessels.mmg`'s module docstring.

    Args:
        p: the ship.
        u: the surge velocity [m/s] (the resistance's sign).
        U: the speed [m/s].
        vd, rd: ``v' = v / U`` and ``r' = r L / U``.
    """
    q = 0.5 * p.rho * p.L * p.d * U**2
    R_0 = p.R_0 * jnp.where(u >= 0, 1.0, -1.0)  # opposing the motion, astern too
    X_H = q * (-R_0 + p.X_vv * vd**2 + p.X_vr * vd * rd + p.X_rr * rd**2 + p.X_vvvv * vd**4)
    Y_H = q * (p.Y_v * vd + p.Y_r * rd + p.Y_vvv * vd**3 + p.Y_vvr * vd**2 * rd
               + p.Y_vrr * vd * rd**2 + p.Y_rrr * rd**3)  # fmt: skip
    N_H = q * p.L * (p.N_v * vd + p.N_r * rd + p.N_vvv * vd**3 + p.N_vvr * vd**2 * rd
                     + p.N_vrr * vd * rd**2 + p.N_rrr * rd**3)  # fmt: skip
    return X_H, Y_H, N_H


def hull_force(p, nu) -> Vec3:
    """``(X_H, Y_H, N_H)``: the hull's forces alone at ``nu = (u, v, r)`` (midship).

    Args:
        p: the ship.
        nu: the velocity through the water.
    """
    nu = as_vec3(nu)
    U, _ = speed_and_drift(nu.u, nu.v)
    U_s = nonzero(U)
    return Vec3(*hull_forces(p, nu.u, U, nu.v / U_s, nu.r * p.L / U_s))


def _mass(p):
    return p.m + p.m_x, p.m + p.m_y, p.x_G * p.m, p.I_zG + p.x_G**2 * p.m + p.J_z


def mass_times(p, w) -> Vec3:
    """``M w`` (module docstring)."""
    m11, m22, m23, m33 = _mass(p)
    w = as_vec3(w)
    return Vec3(m11 * w.x, m22 * w.y + m23 * w.z, m23 * w.y + m33 * w.z)


def mass_solve(p, w) -> Vec3:
    """``M^-1 w``: surge decoupled, a symmetric 2x2 block in sway and yaw."""
    m11, m22, m23, m33 = _mass(p)
    w = as_vec3(w)
    det = m22 * m33 - m23**2
    return Vec3(w.x / m11, (m33 * w.y - m23 * w.z) / det, (m22 * w.z - m23 * w.y) / det)


def coriolis_times(p, V, w) -> Vec3:
    """``C(V) w`` (module docstring: eq. (4)'s terms)."""
    V, w = as_vec3(V), as_vec3(w)
    return Vec3(-(p.m + p.m_y) * V.v * w.z - p.x_G * p.m * V.r * w.z,
                (p.m + p.m_x) * V.u * w.z, p.x_G * p.m * V.u * w.z)  # fmt: skip


def damping_times(p, V, w) -> Vec3:
    """``D(V) w = -F_H(V) (V . w) / (V . V)``, the hull's forces reversed at ``w = V``
    (module docstring)."""
    V, w = as_vec3(V), as_vec3(w)
    f = hull_force(p, V)
    dot = V.u * w.u + V.v * w.v + V.r * w.r
    # V . V > 0 wherever F_H is not zero (F_H(0) = 0); the floor keeps rest finite
    ratio = dot / nonzero(V.u**2 + V.v**2 + V.r**2, 1e-30)
    return Vec3(-f.u * ratio, -f.v * ratio, -f.r * ratio)


def validate(p, name: str = "vessel"):
    """The ship itself if its numbers are finite, its sizes and mass positive and its M
    positive definite, else ``ValueError`` naming the coefficient."""
    check_fields_finite(p, f"{name}.")
    try:
        values = {k: np.asarray(v) for k, v in p._asdict().items()}
    except Exception:  # traced: nothing to check here
        return p
    for key in ("L", "d", "D_p", "A_R", "m", "I_zG", "rho"):
        if not np.all(values[key] > 0):
            raise ValueError(f"{name}.{key} must be > 0, got {values[key]}")
    m11, m22, m23, m33 = (np.asarray(x) for x in _mass(p))
    if not (np.all(m11 > 0) and np.all(m22 > 0) and np.all(m22 * m33 - m23**2 > 0)):
        raise ValueError(f"{name}: the mass matrix M is not positive definite; check m, "
                         "I_zG, x_G and the added masses m_x, m_y, J_z")  # fmt: skip
    return p


def linear_model(p, speed: float):
    """A 3-DOF model of CyberShip II's form (:class:`~usvjax.vessels.hull.VesselParams`)
    for the controllers' laws: the ship's mass and added masses about midship, and its
    hull's linear derivatives at the forward speed ``speed`` [m/s] (``X_u = -(1/2) rho L
    d U R'_0``, the resistance there divided by the speed; ``Y_v = (1/2) rho L d U Y'_v``,
    ``Y_r = (1/2) rho L^2 d U Y'_r``, ``N_v = (1/2) rho L^2 d U N'_v``, ``N_r = (1/2) rho
    L^3 d U N'_r``). The rudder's own damping is not in it.

    Args:
        p: the ship (concrete numbers).
        speed: the forward speed [m/s], > 0.
    """
    f = {k: float(v) for k, v in p._asdict().items()}
    q = 0.5 * f["rho"] * f["L"] * f["d"] * speed
    L = f["L"]
    values = dict(
        m=f["m"], Iz=f["I_zG"] + f["x_G"] ** 2 * f["m"], xg=f["x_G"], X_udot=-f["m_x"],
        Y_vdot=-f["m_y"], Y_rdot=0.0, N_vdot=0.0, N_rdot=-f["J_z"], X_u=-q * f["R_0"],
        Y_v=q * f["Y_v"], Y_r=q * L * f["Y_r"], N_v=q * L * f["N_v"], N_r=q * L**2 * f["N_r"],
    )  # fmt: skip
    zeros = ("X_uu", "X_uuu", "Y_vv", "Y_rv", "Y_vr", "Y_rr", "N_vv", "N_rv", "N_vr", "N_rr")
    return make_vessel("cybership2", **values, **dict.fromkeys(zeros, 0.0))
