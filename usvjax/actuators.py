"""Actuator dynamics: first-order thrusters with a time constant and a rate limit.

The delivered force and moment tau_a (body frame) follow the saturated command with a
first-order lag, its rate bounded per axis (Fossen 2021, "Handbook of Marine Craft
Hydrodynamics and Motion Control", 2nd ed., section 11.2.1, the thruster model
``T tau_a_dot + tau_a = tau_c``)::

    tau_a_dot = clip((sat(tau_c) - tau_a) / T, -rate, rate)

``sat`` is the per-axis limit (:meth:`usvjax.closed_loop.ClosedLoop.delivered`); since the
lag's input stays inside the limits, so does tau_a. The state tau_a joins the closed
loop's state (:class:`usvjax.closed_loop.LoopState`) only when a time constant is given;
it starts at the saturated command at t = 0 (the thrusters were already delivering it).
The rate limit is a hard clip: its gradient is zero where it is active.
"""

from __future__ import annotations

import jax.numpy as jnp

from usvjax.vec3 import Vec3, as_vec3

__all__ = ["actuator_rate"]


def actuator_rate(command, delivered, time_constant, rate_limit=None) -> Vec3:
    """``tau_a_dot`` of the first-order thruster model (module docstring).

    Args:
        command: the saturated commanded tau (a Vec3).
        delivered: the delivered tau_a (a Vec3).
        time_constant: (3,) time constants T [s], > 0.
        rate_limit: None, or (3,) bounds of |tau_a_dot| [N/s, N/s, N m/s].
    """
    rate = (as_vec3(command) - as_vec3(delivered)).map(lambda d, T: d / T, Vec3.of(time_constant))
    if rate_limit is None:
        return rate
    return rate.map(lambda r, m: jnp.clip(r, -m, m), Vec3.of(rate_limit))
