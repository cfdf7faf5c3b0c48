"""Actuator dynamics: first-order thrusters with a time constant and a rate limit.

The delivered force and moment tau_a (body frame) follow the saturated command with a
first-order lag, its rate bounded per axis (Fossen 2021, "Handbook of Marine Craft
Hydrodynamics and Motion Control", 2nd ed., section 11.2.1, the thruster model
``T tau_a_dot + tau_a = tau_c``)::

    tau_a_dot = clip((sat(tau_c) - tau_a) / T, -rate, rate)

``sat`` is the command chain (:meth:`usvjax.simulation.closed_loop.ClosedLoop.delivered`);
since the lag's input stays inside the limits, so does tau_a. The state tau_a joins the
closed loop's state (:class:`usvjax.simulation.closed_loop.LoopState`) only when a time
constant is given; it starts at the saturated command at t = 0 (the thrusters were
already delivering it). The rate limit is a hard clip: its gradient is zero where it is active.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.vec3 import Vec3, as_vec3

__all__ = ["actuator_rate", "smooth_clip", "ForceLimit", "ThrusterLag"]


def smooth_clip(tau, limit, width):
    """A clip of ``tau`` to ``[-limit, limit]`` smoothed over ``width``:
    ``tau - w softplus((tau - m) / w) + w softplus((-m - tau) / w)``, the identity within a
    few w of the limits, never more than ``w ln 2`` from the clip.

    Args:
        tau: the commanded value.
        limit: the bound, > 0.
        width: the smoothing width, > 0.
    """
    return (tau - width * jax.nn.softplus((tau - limit) / width)
            + width * jax.nn.softplus((-limit - tau) / width))  # fmt: skip


class ForceLimit(NamedTuple):
    """A command element: the per-axis limit of the delivered force and moment.

    Attributes:
        max_tau: (3,) limits [N, N, N m].
        smoothing: None (a hard clip), or (3,) widths of a smooth one (:func:`smooth_clip`).
    """

    max_tau: jnp.ndarray
    smoothing: jnp.ndarray | None = None

    def deliver(self, tau) -> Vec3:
        """The command ``tau`` clipped to the limits."""
        limit = Vec3.of(self.max_tau)
        if self.smoothing is not None:
            return as_vec3(tau).map(smooth_clip, limit, Vec3.of(self.smoothing))
        return as_vec3(tau).map(lambda a, m: jnp.clip(a, -m, m), limit)

    def shortfall(self, tau) -> Vec3:
        """Per axis 1 where ``|tau|`` exceeds the limit, else 0."""
        return as_vec3(tau).map(lambda a, m: (jnp.abs(a) > m).astype(a.dtype),
                                Vec3.of(self.max_tau))  # fmt: skip


class ThrusterLag(NamedTuple):
    """A state element (:class:`~usvjax.elements.StateElement`): first-order thrusters
    (module docstring); its state is tau_a, started at the command.

    Attributes:
        time_constant: (3,) T [s].
        rate_limit: None, or (3,) bounds of |tau_a_dot|.
    """

    time_constant: jnp.ndarray
    rate_limit: jnp.ndarray | None = None

    def start(self, command) -> Vec3:
        """tau_a at t = 0: the command then (the thrusters were already delivering it)."""
        return as_vec3(command)

    def rate(self, command, delivered) -> Vec3:
        """tau_a_dot for the saturated ``command`` and the delivered ``tau_a``."""
        return actuator_rate(command, delivered, self.time_constant, self.rate_limit)

    def output(self, delivered) -> Vec3:
        """What reaches the hull: tau_a itself."""
        return delivered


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
