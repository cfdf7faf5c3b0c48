"""C2: the PID controller of section V, (43).

``tau = R^T (Kp (eta_d - eta) + Kd (eta_d_dot - eta_dot) + Ki int(eta_d - eta) dt)``
with the section V gains Kp = Kd = diag(100), Ki = diag(20). The integral is the
controller's state; its derivative is ``eta_d - eta`` (so a sampled controller advances
it by ``Ts * e_k``).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from usvjax.controllers.base import Controller, ControllerOutput
from usvjax.validation import as_float_array, broadcast3, check_fields_finite
from usvjax.vec3 import Vec3, as_vec3

__all__ = ["PIDGains", "PIDState", "pid_gains", "PID"]


class PIDGains(NamedTuple):
    """Diagonals (3,) of Kp, Kd, Ki in (43)."""

    Kp: jnp.ndarray
    Kd: jnp.ndarray
    Ki: jnp.ndarray


class PIDState(NamedTuple):
    integral: Vec3  # int (eta_d - eta) dt


def _diag3(value, name):
    return jnp.asarray(broadcast3(as_float_array(value, name), name))


def validate_pid_gains(gains: PIDGains) -> PIDGains:
    if not isinstance(gains, PIDGains):
        raise ValueError(f"gains must be PIDGains, got {type(gains).__name__}")
    check_fields_finite(gains, "PID gain ")
    return gains


def pid_gains(Kp=100.0, Kd=100.0, Ki=20.0) -> PIDGains:
    """PID gains; scalars broadcast to the three axes. Defaults: section V.

    Args:
        Kp, Kd, Ki: the diagonals of (43), a number for all three axes or three numbers.

    >>> from usvjax.controllers.pid import pid_gains
    >>> pid_gains().Ki.tolist()
    [20.0, 20.0, 20.0]
    """
    return PIDGains(_diag3(Kp, "Kp"), _diag3(Kd, "Kd"), _diag3(Ki, "Ki"))


def _init(gains, model, ref0, eta0, eta_dot0) -> PIDState:
    return PIDState(as_vec3(eta0).map(lambda a: jnp.zeros_like(jnp.asarray(a, dtype=float))))


def _law(ctx, gains: PIDGains, model, state: PIDState, ref, e, e_dot):
    e, e_dot = as_vec3(e), as_vec3(e_dot)
    earth_force = -e * gains.Kp - e_dot * gains.Kd + state.integral * gains.Ki  # (43)
    tau = ctx.heading(ref.eta_d.psi + e.psi).to_body(earth_force)  # R^T at psi = psi_d + e_psi
    return ControllerOutput(tau), PIDState(-e)


PID = Controller(
    name="C2",
    description="PID (43)",
    init=_init,
    law=_law,
    default_gains=pid_gains,
    validate_gains=validate_pid_gains,
    tunable=("Kp", "Kd", "Ki"),
    paper_row="C2",
    color="tab:orange",
)
