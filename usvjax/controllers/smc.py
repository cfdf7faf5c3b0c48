"""C3 (DOB sliding-mode control, ref. [16]) and C4 (adaptive SMC with RBFNN and DOB).

Sliding surface (20): ``s = K e + e_dot``. Control law (22), as resolved in DESIGN.md
section 6::

    R tau = -(rho + Kv s + d_m_hat + xi sat(s) + d_s_hat)
    rho   = M0 (K e_dot - eta_d_ddot) - C0 (eta_d_dot - K e) - D0 eta_dot

The paper prints ``C0 (eta_d_dot - k e_dot)`` in one line of (21) and ``C0 (eta_d_dot -
k e)`` in (22); ``K e`` is the one for which (39) holds, since
``eta_dot = s + eta_d_dot - K e``. ``sat`` (23) is elementwise ``clip(s / Delta, -1, 1)``.
M0, C0, D0 are the controller's *nominal* model at the measured psi and V.

C4 adds the RBFNN estimate ``d_m_hat = W_hat h(p)`` with ``W_hat_dot = s h^T / delta``
(24)-(30); C3 is the same law with ``d_m_hat = 0`` (same K, Kv, xi, H, Delta).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from usvjax._validation import check_fields_finite, check_positive
from usvjax.controllers.base import Controller, ControllerOutput, tracking_errors
from usvjax.controllers.observer import (
    observer_derivative,
    observer_estimate,
    observer_initial_state,
)
from usvjax.controllers.rbf import INPUT_SIZE, default_centres, rbf_features, rbf_input
from usvjax.vessel import earth_frame_matrices, mass_matrix_inverse, rotation

__all__ = ["SMCGains", "SMCState", "smc_gains", "DOB_SMC", "ASMC", "saturation"]


class SMCGains(NamedTuple):
    """Gains of C3/C4 (section V values by default).

    Attributes:
        K, Kv, xi, H: diagonals (3,) of the surface slope K (20), the linear gain Kv,
            the switching gain xi (22) and the observer gain H (32)-(33).
        delta: adaptation constant of the RBFNN law (30) (C4 only).
        Delta: boundary-layer width of sat (23).
        centres: (n, 12) RBF centres c_j (C4 only).
        width: RBF width b (26) (C4 only).
    """

    K: jnp.ndarray
    Kv: jnp.ndarray
    xi: jnp.ndarray
    H: jnp.ndarray
    delta: jnp.ndarray
    Delta: jnp.ndarray
    centres: jnp.ndarray
    width: jnp.ndarray


class SMCState(NamedTuple):
    Z: jnp.ndarray  # observer internal state (3,)
    W_hat: jnp.ndarray  # RBF output weights (3, n); stays zero in C3


def saturation(s: jnp.ndarray, Delta: jnp.ndarray) -> jnp.ndarray:
    """sat(s) (23), elementwise with boundary layer Delta."""
    return jnp.clip(s / Delta, -1.0, 1.0)


def validate_smc_gains(g: SMCGains) -> SMCGains:
    check_fields_finite(g, "SMC gain ")
    check_positive(g.Delta, "Delta (boundary layer of sat (23))")
    check_positive(g.delta, "delta (RBFNN adaptation constant (30))")
    check_positive(g.width, "width (RBF width b (26))")
    check_positive(jnp.abs(jnp.asarray(g.H)), "H (observer gain (32)-(33), must be invertible)")
    centres = jnp.asarray(g.centres)
    if centres.ndim < 2 or centres.shape[-1] != INPUT_SIZE:
        raise ValueError(f"RBF centres must have shape (n, {INPUT_SIZE}), got {centres.shape}")
    return g


def smc_gains(
    K=10.0,
    Kv=100.0,
    xi=100.0,
    H=0.1309,
    delta=0.1,
    Delta=0.1,
    centres=None,
    width=10.0,
    n_nodes: int = 5,
) -> SMCGains:
    """Gains for C3/C4; scalars broadcast to the three axes. Defaults: section V.

    >>> from usvjax.controllers.smc import smc_gains
    >>> smc_gains(Kv=50.0).Kv.tolist()
    [50.0, 50.0, 50.0]
    """

    def diag3(v):
        return jnp.array(jnp.broadcast_to(jnp.asarray(v, dtype=float), (3,)))

    gains = SMCGains(
        K=diag3(K), Kv=diag3(Kv), xi=diag3(xi), H=diag3(H),
        delta=jnp.asarray(delta, dtype=float), Delta=jnp.asarray(Delta, dtype=float),
        centres=default_centres(n_nodes) if centres is None else jnp.asarray(centres, float),
        width=jnp.asarray(width, dtype=float),
    )  # fmt: skip
    return validate_smc_gains(gains)


def _init(gains: SMCGains, model, ref0, eta0, eta_dot0) -> SMCState:
    n = gains.centres.shape[-2]
    Z0 = observer_initial_state(gains.H, eta_dot0)
    return SMCState(Z0, jnp.zeros((3, n), dtype=Z0.dtype))


def _make_law(use_rbf: bool):
    def law(gains: SMCGains, model, state: SMCState, ref, eta, eta_dot):
        psi = eta[2]
        R = rotation(psi)
        V = R.T @ eta_dot
        M0, C0, D0 = earth_frame_matrices(model, psi, V)
        e, e_dot = tracking_errors(ref, eta, eta_dot)
        s = gains.K * e + e_dot
        rho = (
            M0 @ (gains.K * e_dot - ref.eta_d_ddot)
            - C0 @ (ref.eta_d_dot - gains.K * e)
            - D0 @ eta_dot
        )
        d_s_hat = observer_estimate(state.Z, gains.H, eta_dot)
        if use_rbf:
            h = rbf_features(rbf_input(ref, e, e_dot), gains.centres, gains.width)
            d_m_hat = state.W_hat @ h
            W_dot = jnp.outer(s, h) / gains.delta
        else:
            d_m_hat = jnp.zeros_like(s)
            W_dot = jnp.zeros_like(state.W_hat)
        R_tau = -(rho + gains.Kv * s + d_m_hat + gains.xi * saturation(s, gains.Delta) + d_s_hat)
        M0_inv = R @ mass_matrix_inverse(model) @ R.T
        Z_dot = observer_derivative(gains.H, M0_inv, C0, D0, eta_dot, R_tau, d_s_hat)
        return ControllerOutput(R.T @ R_tau, d_s_hat, d_m_hat), SMCState(Z_dot, W_dot)

    return law


DOB_SMC = Controller(
    name="C3",
    description="DOB sliding-mode control [16]",
    init=_init,
    law=_make_law(use_rbf=False),
    default_gains=smc_gains,
    validate_gains=validate_smc_gains,
    # errors of ~1e-4 m at positions of tens of metres: float32 MIAC is off by up to 85 %
    float32_ok=False,
)

ASMC = Controller(
    name="C4",
    description="adaptive SMC with RBFNN and DOB (22)",
    init=_init,
    law=_make_law(use_rbf=True),
    default_gains=smc_gains,
    validate_gains=validate_smc_gains,
    # errors of ~1e-4 m at positions of tens of metres: float32 MIAC is off by up to 85 %
    float32_ok=False,
)
