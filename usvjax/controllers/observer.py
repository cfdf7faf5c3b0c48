"""The disturbance observer (31)-(33) shared by C3 and C4.

``Z_dot = L (C0 eta_dot + D0 eta_dot - R tau) - L d_s_hat``,
``d_s_hat = Z + P``, ``P = H^-1 eta_dot``, ``L = H^-1 M0^-1`` at the current psi.

Since ``P_dot = H^-1 eta_ddot = L M0 eta_ddot`` holds exactly even though M0 turns with
psi, the estimation error obeys (35): ``d_tilde_dot = -L d_tilde + mu`` with ``mu``
containing d_m, so the observer estimates the lumped ``d_s + d_m`` (DESIGN.md section 6).
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["observer_estimate", "observer_derivative", "observer_initial_state"]


def observer_estimate(Z: jnp.ndarray, H: jnp.ndarray, eta_dot: jnp.ndarray) -> jnp.ndarray:
    """d_s_hat = Z + H^-1 eta_dot (31), (33); H is the diagonal (3,)."""
    return Z + eta_dot / H


def observer_initial_state(H: jnp.ndarray, eta_dot0: jnp.ndarray) -> jnp.ndarray:
    """Z(0) = -H^-1 eta_dot(0), so that d_s_hat(0) = 0 (DESIGN.md section 6)."""
    return -jnp.asarray(eta_dot0, dtype=float) / H


def observer_derivative(
    H: jnp.ndarray,
    M0_inv: jnp.ndarray,
    C0: jnp.ndarray,
    D0: jnp.ndarray,
    eta_dot: jnp.ndarray,
    R_tau: jnp.ndarray,
    d_s_hat: jnp.ndarray,
) -> jnp.ndarray:
    """Z_dot (31) with L = H^-1 M0^-1 (32)."""
    return (M0_inv @ ((C0 + D0) @ eta_dot - R_tau - d_s_hat)) / H
