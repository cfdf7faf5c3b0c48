"""What every controller shares: the reference, the output, the interface, the errors.

A controller is a pair of pure functions (``init``, ``law``) bundled in a
:class:`Controller`. The closed loop integrates the controller's own state from the
derivative that ``law`` returns: inside RK4 ("continuous" mode) or by one forward-Euler
step per sample ("sampled" mode), DESIGN.md section 7.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import jax.numpy as jnp

from usvjax.trajectories import Reference
from usvjax.vec3 import Vec3, as_vec3

__all__ = ["Reference", "ControllerOutput", "Controller", "tracking_errors"]


class ControllerOutput(NamedTuple):
    """Body-frame control tau, and the controller's disturbance estimates (each a Vec3).

    ``d_s_hat`` (the observer (31)) and ``d_m_hat`` (the RBFNN (24)) are zero for a
    controller without them, so every controller's history has the same shape.
    """

    tau: jnp.ndarray
    d_s_hat: jnp.ndarray
    d_m_hat: jnp.ndarray


class Controller(NamedTuple):
    """A controller as a pair of pure functions.

    Attributes:
        name: short label ("C2", "C3", "C4").
        description: one line for tables and figures.
        init: ``init(gains, model, ref0, eta0, eta_dot0) -> state`` (a pytree); ``ref0``
            is the reference at t = 0.
        law: ``law(gains, model, state, ref, eta, eta_dot) -> (ControllerOutput, state_dot)``
            where ``state_dot`` has the structure of ``state``. ``eta``, ``eta_dot`` and
            the outputs are :class:`~usvjax.vec3.Vec3` (a law also accepts (3,) arrays);
            keep states as Vec3s or scalars too, not (3,) arrays, so a batch of
            rollouts stays structure-of-arrays (see :mod:`usvjax.vec3`). Inside a
            rollout every per-axis ``(3,)`` gain arrives as a ``Vec3``
            (``split_per_axis_gains`` in ``usvjax/simulate.py``), so use such gains
            componentwise (``Vec3`` arithmetic, ``g.K[0]``), not as matrices.
        default_gains: ``() -> gains``, the paper's section V values.
        validate_gains: ``(gains) -> gains``, raising ``ValueError`` on bad values.
        float32_ok: whether float32 reproduces float64 MIAC within 1 % on SET1/SET2;
            :func:`usvjax.simulate` refuses float32 where it does not.
    """

    name: str
    description: str
    init: Callable[..., Any]
    law: Callable[..., tuple[ControllerOutput, Any]]
    default_gains: Callable[[], Any]
    validate_gains: Callable[[Any], Any]
    float32_ok: bool = True


def tracking_errors(ref: Reference, eta, eta_dot) -> tuple[Vec3, Vec3]:
    """e = eta - eta_d and e_dot = eta_dot - eta_d_dot (20); psi is not wrapped."""
    return as_vec3(eta) - ref.eta_d, as_vec3(eta_dot) - ref.eta_d_dot
