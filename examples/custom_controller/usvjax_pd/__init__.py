"""A PD controller for usvjax, as a separate package (an example of a plugin).

``tau = R^T (-Kp (eta - eta_d) - Kd (eta_dot - eta_d_dot))``: the paper's PID (43)
without its integral, so it leaves a steady error against the constant part of d_s.

The whole plugin is this file plus the entry point in ``pyproject.toml``::

    [project.entry-points."usvjax.controllers"]
    PD = "usvjax_pd:PD"

After ``pip install ./examples/custom_controller``, ``usvjax reproduce --controllers
C2,PD``, ``usvjax sweep --controllers PD`` and ``usvjax tune --controller PD`` work.
Without installing, ``usvjax.register_controller(usvjax_pd.PD)`` does the same in-process.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from usvjax import Controller, ControllerOutput
from usvjax.vec3 import as_vec3

__all__ = ["PD", "PDGains", "pd_gains"]


class PDGains(NamedTuple):
    """Diagonals (3,) of Kp and Kd."""

    Kp: jnp.ndarray
    Kd: jnp.ndarray


def pd_gains(Kp=100.0, Kd=100.0) -> PDGains:
    """PD gains; a scalar is used on all three axes.

    Args:
        Kp: proportional gain [N/m, N m/rad], > 0.
        Kd: derivative gain [N s/m, N m s/rad], > 0.
    """
    return validate_pd_gains(
        PDGains(*(jnp.broadcast_to(jnp.asarray(g, dtype=float), (3,)) for g in (Kp, Kd)))
    )


def validate_pd_gains(gains: PDGains) -> PDGains:
    """Refuse gains that are not PDGains, not finite, or not positive."""
    if not isinstance(gains, PDGains):
        raise ValueError(f"gains must be PDGains, got {type(gains).__name__}")
    for name, value in zip(gains._fields, gains, strict=True):
        try:
            arr = np.asarray(value, dtype=float)
        except Exception:  # traced: checked at the edge, on concrete numbers
            continue
        if arr.shape != (3,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
            raise ValueError(f"PD gain {name} must be three positive numbers, got {arr}")
    return gains


class PDState(NamedTuple):
    """A PD controller has no state of its own; the loop still needs a pytree."""


def _init(gains, model, ref0, eta0, eta_dot0) -> PDState:
    return PDState()


def _law(ctx, gains: PDGains, model, state: PDState, ref, e, e_dot):
    e, e_dot = as_vec3(e), as_vec3(e_dot)
    earth_force = -e * gains.Kp - e_dot * gains.Kd
    tau = ctx.heading(ref.eta_d.psi + e.psi).to_body(earth_force)  # R^T at psi = psi_d + e_psi
    return ControllerOutput(tau), PDState()


PD = Controller(
    name="PD",
    description="PD (example plugin)",
    init=_init,
    law=_law,
    default_gains=pd_gains,
    validate_gains=validate_pd_gains,
    tunable=("Kp", "Kd"),
    ranges={"Kp": (0.0, float("inf")), "Kd": (0.0, float("inf"))},
    color="tab:red",
)
