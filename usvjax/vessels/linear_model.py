"""Linearisation of the nonlinear vessel model by autodiff, and the paper's (13)-(19).

About the equilibrium (13)/(49): ``u = u0, v = r = 0, delta_r = 0, T = T0`` at heading
``psi0``. :func:`linearise` returns the full 3-DOF model ``x = [eta, V]`` (6 states, input
tau), the Jacobian of the hydrodynamic force, the water-jet input matrix, and the
paper's reduced coefficients assembled into (17)-(19) with ``x = [u, beta, psi, r]``,
``delta = [T, delta_r]``:

- surge (14): ``du_dot = a_u du + b_u dT``; closed form ``a_u = X_u / (m - X_udot)``,
  ``b_u = 1 / (m - X_udot)`` (the paper prints ``m - X_u``: a typesetting slip).
- yaw (15), Nomoto's first-order model ``tau_r dr_dot + dr = b_r d(delta_r)`` of the
  sway-yaw subsystem: ``b_r`` its DC gain, ``tau_r`` from matching the first moment of
  the transfer function (Nomoto's T1 + T2 - T3). The paper prints
  ``b_r = T0 x_delta_r / (Iz - N_rdot)``, which is the input entry ``b_r / tau_r`` of (19)
  when sway coupling is neglected; :attr:`LinearModel.b_r_decoupled` gives that value.
- sideslip (16): ``tau_beta dbeta_dot + dbeta = -K_beta dr`` from the sway row, with
  ``beta = v / u0`` to first order.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import VesselParams, body_acceleration, coriolis_times, damping_times
from usvjax.vessels.matrices import mass_matrix, mass_matrix_inverse, rotation
from usvjax.vessels.waterjet import X_DELTA_R, waterjet_force

__all__ = ["LinearModel", "linearise", "hydrodynamic_force"]


class LinearModel(NamedTuple):
    """The linearised vessel about (V0 = [u0, 0, 0], psi0, T0, delta_r = 0)."""

    A: jnp.ndarray  # (6, 6) d[eta_dot, V_dot]/d[eta, V]
    B: jnp.ndarray  # (6, 3) d[eta_dot, V_dot]/d tau
    N: jnp.ndarray  # (3, 3) d(C'(V) V + D'(V) V)/dV at V0
    tau0: jnp.ndarray  # (3,) force holding V0 against C'V + D'V
    B_jet: jnp.ndarray  # (3, 2) d tau / d[T, delta_r] of (11) at (T0, 0)
    a_u: jnp.ndarray
    b_u: jnp.ndarray
    tau_r: jnp.ndarray
    b_r: jnp.ndarray
    b_r_decoupled: jnp.ndarray
    tau_beta: jnp.ndarray
    K_beta: jnp.ndarray
    A4: jnp.ndarray  # (4, 4) of (18), x = [u, beta, psi, r]
    B4: jnp.ndarray  # (4, 2) of (19), delta = [T, delta_r]


def hydrodynamic_force(params: VesselParams, V):
    """C'(V) V + D'(V) V: what the thrust must balance to hold V in still water.

    A Vec3 in, a Vec3 out; a (3,) array in, a (3,) array out.
    """
    Vv = as_vec3(V)
    force = coriolis_times(params, Vv, Vv) + damping_times(params, Vv, Vv)
    return force if isinstance(V, Vec3) else jnp.asarray(force)


def linearise(params: VesselParams, u0=3.0, psi0=0.0, T0=10.0, x_delta_r=X_DELTA_R) -> LinearModel:
    """Linearise (5)-(7) and (11) about the equilibrium (13) with ``jax.jacfwd``.

    Args:
        params: the vessel.
        u0: equilibrium surge speed [m/s] (13).
        psi0: equilibrium heading [rad].
        T0: equilibrium thrust [N].
        x_delta_r: the nozzle's lever arm [m] of (11).

    >>> from usvjax import cybership2
    >>> lin = linearise(cybership2())
    >>> round(float(lin.a_u), 6)  # X_u / (m - X_udot) = -0.72253 / 25.8
    -0.028005
    """
    return _linearise(params, u0, psi0, T0, x_delta_r)


@jax.jit
def _linearise(params, u0, psi0, T0, x_delta_r) -> LinearModel:
    # One program for every vessel and operating point (they are its arguments): run
    # operation by operation, the Jacobians and the assembly below compile some 150
    # small programs, seconds before the first answer even from a warm cache.
    dtype = jnp.result_type(float)
    V0 = jnp.array([u0, 0.0, 0.0], dtype=dtype)
    psi0 = jnp.asarray(psi0, dtype=dtype)
    tau0 = hydrodynamic_force(params, V0)
    x0 = jnp.concatenate([jnp.array([0.0, 0.0], dtype=dtype), psi0[None], V0])

    def f(x, tau):
        eta, V = x[:3], x[3:]
        eta_dot = rotation(eta[2]) @ V
        return jnp.concatenate([eta_dot, body_acceleration(params, eta[2], V, tau, jnp.zeros(3))])

    A = jax.jacfwd(f, argnums=0)(x0, tau0)
    B = jax.jacfwd(f, argnums=1)(x0, tau0)
    N = jax.jacfwd(lambda V: hydrodynamic_force(params, V))(V0)
    B_jet = jax.jacfwd(lambda d: waterjet_force(d[0], d[1], x_delta_r))(
        jnp.array([T0, 0.0], dtype=dtype)
    )
    A_V = A[3:, 3:]  # body-velocity block: -M'^-1 N
    B_delta = mass_matrix_inverse(params) @ B_jet  # V_dot per [T, delta_r]

    a_u, b_u = A_V[0, 0], B_delta[0, 0]
    # sway-yaw subsystem, input delta_r, output r: G(s) = c (sI - A)^-1 b
    A2, b2, c2 = A_V[1:, 1:], B_delta[1:, 1], jnp.array([0.0, 1.0])
    A2_inv_b = jnp.linalg.solve(A2, b2)
    b_r = -c2 @ A2_inv_b  # DC gain
    tau_r = (c2 @ jnp.linalg.solve(A2, A2_inv_b)) / b_r  # first-moment match
    b_r_decoupled = T0 * x_delta_r / mass_matrix(params)[2, 2]
    # sway row with beta = v / u0: beta_dot = A2[0,0] beta + A2[0,1] / u0 r
    tau_beta = -1.0 / A2[0, 0]
    K_beta = A2[0, 1] / (u0 * A2[0, 0])

    zero = jnp.zeros_like(a_u)
    A4 = jnp.array([
        [a_u, zero, zero, zero],
        [zero, -1.0 / tau_beta, zero, -K_beta / tau_beta],
        [zero, zero, zero, 1.0 + zero],
        [zero, zero, zero, -1.0 / tau_r],
    ])  # fmt: skip
    B4 = jnp.array([[b_u, zero], [zero, zero], [zero, zero], [zero, b_r / tau_r]])
    return LinearModel(
        A, B, N, tau0, B_jet, a_u, b_u, tau_r, b_r, b_r_decoupled, tau_beta, K_beta, A4, B4
    )
