"""The disturbance observer (31)-(33) shared by C3 and C4.

``Z_dot = L (C0 eta_dot + D0 eta_dot - R tau) - L d_s_hat``,
``d_s_hat = Z + P``, ``P = H^-1 eta_dot``, ``L = H^-1 M0^-1`` at the current psi.

Since ``P_dot = H^-1 eta_ddot = L M0 eta_ddot`` holds exactly even though M0 turns with
psi, the estimation error obeys (35): ``d_tilde_dot = -L d_tilde + mu`` with ``mu``
containing d_m, so the observer estimates the lumped ``d_s + d_m`` (docs/design.md section 6).
"""

from __future__ import annotations

from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import (
    Heading,
    VesselParams,
    coriolis_times,
    damping_times,
    mass_solve,
    mass_times,
    skew_times,
)

__all__ = ["observer_estimate", "observer_derivative", "observer_initial_state"]


def observer_estimate(Z, H, eta_dot) -> Vec3:
    """d_s_hat = Z + H^-1 eta_dot (31), (33); H is the diagonal (3,)."""
    return as_vec3(Z) + as_vec3(eta_dot) / H


def observer_initial_state(H, eta_dot0) -> Vec3:
    """Z(0) = -H^-1 eta_dot(0), so that d_s_hat(0) = 0 (docs/design.md section 6)."""
    return -as_vec3(eta_dot0) / H


def observer_derivative(H, model: VesselParams, heading: Heading, V, R_tau, d_s_hat) -> Vec3:
    """Z_dot (31) with L = H^-1 M0^-1 (32), on the controller's nominal ``model``.

    ``Z_dot = M0^-1 ((C0 + D0) eta_dot - R tau - d_s_hat) / H`` with the earth-frame
    matrices of (12) applied as products: ``(C0 + D0) eta_dot = R (C' - M' S(r) + D') V``
    (because ``R^T eta_dot = V``) and ``M0^-1 w = R M'^-1 R^T w``.
    """
    V = as_vec3(V)
    S_V = skew_times(V.r, V)
    body = coriolis_times(model, V, V) - mass_times(model, S_V) + damping_times(model, V, V)
    w = heading.to_earth(body) - R_tau - d_s_hat
    return heading.to_earth(mass_solve(model, heading.to_body(w))) / H
