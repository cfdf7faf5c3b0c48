"""The elements a :class:`~usvjax.elements.disturbances.DisturbanceParams` holds, by what each
contributes to the closed loop (:mod:`usvjax.simulation.closed_loop` folds over these tuples):

- force elements (``earth_force(x)``, joining d_s (47)): the sea's first-order force,
  the wind's load, then ``dist.elements`` (:func:`~usvjax.elements.plant_force_elements`);
- velocity elements (``earth_velocity(t)``, added to the hull's ground velocity): the
  current;
- command elements (``deliver(tau)``, ``shortfall(tau)``), in the order the command meets
  them: the registered ones of ``dist.elements`` (``[actuators.<name>]``), the thruster
  allocation, then the per-axis force limit;
- state elements (``start(command)``, ``rate(command, state)``, ``output(state)``), in
  the order the delivered command meets them after the command chain: the thrusters'
  lag, then the registered ones of ``dist.elements``;
- measurement elements (``sample(k)`` -> ``(n_eta, n_eta_dot)`` added to what the
  controller sees): the sensors' noise, then the registered ones (``[sensors.<name>]``).

Each tuple is built at trace time from the parameters' structure (which fields are
set), so it is static; the numbers inside stay leaves.
"""

from __future__ import annotations

from usvjax.elements.actuators import ForceLimit, ThrusterLag
from usvjax.elements.base import (
    plant_force_elements,
    registered_command_elements,
    registered_measurement_elements,
    registered_state_elements,
)
from usvjax.elements.current import Current

__all__ = [
    "plant_force_elements", "velocity_elements", "command_elements", "state_elements",
    "measurement_elements",
]  # fmt: skip


def velocity_elements(dist) -> tuple:
    """The current, if any.

    Args:
        dist: the :class:`~usvjax.elements.disturbances.DisturbanceParams`.
    """
    if dist.current is None:
        return ()
    return (Current(dist.current, dist.current_variation),)


def command_elements(dist) -> tuple:
    """The registered command elements, the allocation, then the force limit, those that
    are set.

    Args:
        dist: the :class:`~usvjax.elements.disturbances.DisturbanceParams`.
    """
    chain = registered_command_elements(dist)
    chain = chain + (() if dist.thrusters is None else (dist.thrusters,))
    if dist.max_tau is not None:
        chain = chain + (ForceLimit(dist.max_tau, dist.tau_smoothing),)
    return chain


def state_elements(dist) -> tuple:
    """The thrusters' lag, if set, then the registered state elements.

    Args:
        dist: the :class:`~usvjax.elements.disturbances.DisturbanceParams`.
    """
    lag = () if dist.tau_time_constant is None else (
        ThrusterLag(dist.tau_time_constant, dist.tau_rate_limit),)  # fmt: skip
    return lag + registered_state_elements(dist)


def measurement_elements(dist) -> tuple:
    """The sensors' noise, if any, then the registered measurement elements.

    Args:
        dist: the :class:`~usvjax.elements.disturbances.DisturbanceParams`.
    """
    return (() if dist.noise is None else (dist.noise,)) + registered_measurement_elements(dist)
