"""C1: the linear-model controller of ref. [15], as a documented reconstruction.

The paper gives only C1's gains (k_v = 100, k_c1 = k_c2 = 1, d_w = 0.1, filter time
constant 0.1, gamma_u = gamma_beta = gamma_r = 0.01) and its model (13)-(19); Shin et
al.'s law itself is not public here. This module is **our reconstruction** (docs/design.md
section 6): an adaptive dynamic-surface controller every model term of which is the
linearisation at the equilibrium (13)/(49), ``u0 = 3, v = r = 0, T0 = 10``, at
``psi0 = psi_d(0)``, the rotation included. That frozen frame is what makes it a linear
controller, good near the equilibrium (SET1 keeps psi = psi0) and poor away from it
(SET2 turns the heading through 2 pi).

With ``R0 = R(psi0)``, ``Kc = diag(k_c1, k_c1, k_c2)``, ``V0 = [u0, 0, 0]`` and the
linearised hydrodynamic force ``n(V) ~ tau0 + N (V - V0)`` (``tau0``, ``N`` from
:func:`usvjax.vessels.linear_model.linearise`, i.e. ``jax.jacfwd`` of ``C'(V) V + D'(V) V``)::

    z1        = R0^T (eta - eta_d)                      first surface, frozen frame
    alpha     = clip(R0^T eta_d_dot - Kc z1, +-v_max)   virtual body-velocity command
    alpha_f'  = (alpha - alpha_f) / tau_f               dynamic-surface filter, tau_f = 0.1
    z2        = V - alpha_f                             second surface
    tau       = tau0 + N (V - V0) + M' alpha_f' - k_v z2 - d_hat - d_w tanh(z2 / eps_w)
    d_hat'    = z2 / gamma                              per channel [u, beta (sway), r]

The kinematics used by the design is the frozen ``eta_dot = R0 V``; the body velocity V
is measured (the ship's own log and gyro). Lyapunov function
``1/2 z2' M' z2 + gamma/2 |d - d_hat|^2`` gives the adaptive law ``d_hat' = z2 / gamma``
(the paper's convention for adaptation constants, as in its (30) with 1/delta).

Choices the paper leaves open, each ours: the law above; the command limit
``v_max = (2 u0, 2 u0, 1 rad/s)`` (without it the frozen frame's positive feedback on
SET2's back straight, where psi = psi0 + pi, grows the error exponentially until the
ship spins); the robust term
``d_w tanh(z2 / eps_w)`` with ``eps_w = 0.1``; ``alpha_f(0) = alpha(0)`` (a filter started
at zero would command a stop at t = 0); ``d_hat(0) = 0``; psi0 read from the reference
at t = 0; the full 3-DOF tau output (through the two water-jet inputs of (11) alone no
controller could hold the paper's constant 3-DOF d_s).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.backend.context import PLAIN
from usvjax.controllers.base import Controller, ControllerOutput
from usvjax.validation import (
    as_float_array,
    broadcast3,
    check_fields_finite,
    check_nonnegative,
    check_positive,
)
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import Heading, mass_times
from usvjax.vessels.linear_model import hydrodynamic_force

__all__ = ["LinearGains", "LinearState", "linear_gains", "LINEAR"]


class LinearGains(NamedTuple):
    """C1 gains (section V values by default) and its equilibrium.

    Attributes:
        k_v: velocity-surface gain (N per m/s).
        k_c1, k_c2: position and heading gains of the first surface (1/s).
        d_w: size of the robust term.
        filter_tau: time constant of the dynamic-surface filter (s).
        gamma: (3,) adaptation constants gamma_u, gamma_beta, gamma_r.
        u0: equilibrium surge speed (m/s) of (13)/(49).
        eps_w: width of the robust term's tanh (ours; not in the paper).
        v_max: (3,) limits of the virtual body-velocity command [m/s, m/s, rad/s]
            (ours; not in the paper): the design is valid near u0, so it never asks
            for more than twice the equilibrium speed.
    """

    k_v: jnp.ndarray
    k_c1: jnp.ndarray
    k_c2: jnp.ndarray
    d_w: jnp.ndarray
    filter_tau: jnp.ndarray
    gamma: jnp.ndarray
    u0: jnp.ndarray
    eps_w: jnp.ndarray
    v_max: jnp.ndarray


class LinearState(NamedTuple):
    alpha_f: Vec3  # filtered virtual body-velocity command
    d_hat: Vec3  # lumped constant-disturbance estimate, body frame
    psi0: jnp.ndarray  # frozen linearisation heading (constant)


def validate_linear_gains(g: LinearGains) -> LinearGains:
    if not isinstance(g, LinearGains):
        raise ValueError(f"gains must be LinearGains, got {type(g).__name__}")
    check_fields_finite(g, "C1 gain ")
    # The signs the design needs: both surfaces converge only with positive gains, and
    # the linearisation is about forward motion at u0 > 0 (13)/(49).
    check_positive(g.k_v, "k_v (C1 velocity-surface gain)")
    check_positive(g.k_c1, "k_c1 (C1 position gain)")
    check_positive(g.k_c2, "k_c2 (C1 heading gain)")
    check_nonnegative(g.d_w, "d_w (C1 robust-term size)")
    check_positive(g.u0, "u0 (C1 equilibrium surge speed (13))")
    check_positive(g.filter_tau, "filter_tau (C1 dynamic-surface filter time constant)")
    check_positive(g.gamma, "gamma (C1 adaptation constants)")
    check_positive(g.eps_w, "eps_w (C1 robust-term width)")
    check_positive(g.v_max, "v_max (C1 virtual-command limits)")
    return g


def linear_gains(
    k_v=100.0,
    k_c1=1.0,
    k_c2=1.0,
    d_w=0.1,
    filter_tau=0.1,
    gamma=0.01,
    u0=3.0,
    eps_w=0.1,
    v_max=(6.0, 6.0, 1.0),
) -> LinearGains:
    """C1 gains; defaults are the paper's section V values (and ``eps_w = 0.1``).

    Args:
        k_v: velocity-error gain, > 0.
        k_c1, k_c2: position-error gains of the virtual command (surge/sway, yaw), > 0.
        d_w: robust-term amplitude.
        filter_tau: time constant of the dynamic-surface filter [s], > 0.
        gamma: per-axis adaptation gains of the disturbance estimate, > 0.
        u0: the surge speed of the linearisation [m/s], > 0.
        eps_w: width of the robust term's tanh.
        v_max: per-axis limit of the virtual command.

    >>> from usvjax.controllers.linear import linear_gains
    >>> linear_gains().gamma.tolist()
    [0.01, 0.01, 0.01]
    """

    def f(v, name):
        return jnp.asarray(as_float_array(v, name))

    def diag3(v, name):
        return jnp.asarray(broadcast3(v, name))

    gains = LinearGains(
        f(k_v, "k_v"), f(k_c1, "k_c1"), f(k_c2, "k_c2"), f(d_w, "d_w"),
        f(filter_tau, "filter_tau"), diag3(gamma, "gamma"), f(u0, "u0"), f(eps_w, "eps_w"),
        diag3(v_max, "v_max"),
    )  # fmt: skip
    return validate_linear_gains(gains)


def _virtual_command(g: LinearGains, frozen: Heading, ref, e) -> Vec3:
    z1 = frozen.to_body(as_vec3(e))
    kc = (g.k_c1, g.k_c1, g.k_c2)
    v_max = as_vec3(g.v_max)
    return (frozen.to_body(ref.eta_d_dot) - z1 * kc).map(
        lambda a, lim: jnp.clip(a, -lim, lim), v_max
    )


def _init(g: LinearGains, model, ref0, eta0, eta_dot0) -> LinearState:
    psi0 = jnp.asarray(ref0.eta_d[2])
    alpha0 = _virtual_command(g, PLAIN.heading(psi0), ref0, as_vec3(eta0) - ref0.eta_d)
    return LinearState(alpha0, alpha0 * 0.0, psi0)


def _law(ctx, g: LinearGains, model, state: LinearState, ref, e, e_dot):
    e = as_vec3(e)
    # the measured body velocity, from eta_dot = eta_d_dot + e_dot and psi = psi_d + e_psi
    V = ctx.heading(ref.eta_d.psi + e.psi).to_body(ref.eta_d_dot + e_dot)
    alpha = _virtual_command(g, ctx.heading(state.psi0), ref, e)
    alpha_f_dot = (alpha - state.alpha_f) / g.filter_tau
    z2 = V - state.alpha_f
    zero = jnp.zeros_like(g.u0)
    V0 = Vec3(g.u0, zero, zero)
    tau0, N = jax.jvp(lambda v: hydrodynamic_force(model, v), (V0,), (V - V0,))
    # tau0 + N (V - V0): the hydrodynamic force linearised at V0, by forward-mode autodiff
    tau = (
        tau0
        + N
        + mass_times(model, alpha_f_dot)
        - z2 * g.k_v
        - state.d_hat
        - z2.map(lambda a: g.d_w * jnp.tanh(a / g.eps_w))
    )
    d_hat_dot = z2 / g.gamma
    return ControllerOutput(tau), LinearState(alpha_f_dot, d_hat_dot, jnp.zeros_like(state.psi0))


LINEAR = Controller(
    name="C1",
    description="linear-model adaptive DSC [15] (reconstruction)",
    init=_init,
    law=_law,
    default_gains=linear_gains,
    validate_gains=validate_linear_gains,
    tunable=("k_v", "k_c1", "k_c2", "gamma"),
    ranges={g: (0.0, float("inf")) for g in ("k_v", "k_c1", "k_c2", "u0")},
    paper_row="C1",
    color="tab:purple",
)
