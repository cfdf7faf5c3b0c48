"""The elements of a rollout by what each contributes to the closed loop
(:mod:`usvjax.simulation.closed_loop` folds over these tuples). Each is the elements of
one role (:mod:`usvjax.elements.base`) in the order of the rollout's tuple, whose layout
(:mod:`usvjax.elements.plant`) is the order each role applies them:

- force elements (``earth_force(x)``): d_m (44)-(46), d_s (47), the sea's first-order
  force, the wind's load, then the registered ones
  (:func:`~usvjax.elements.plant_force_elements`); each joins the recorded force its
  ``channel`` names (:func:`channel_of`: ``"d_m"`` or, by default, ``"d_s"``);
- velocity elements (``earth_velocity(t)``, added to the hull's ground velocity): the
  current;
- command elements (``deliver(tau)``, ``shortfall(tau)``; ``deliver(tau, V)``,
  ``shortfall(tau, V)`` for one that reads the hull's velocity through the water,
  :func:`deliver`), in the order the command meets them: the registered ones
  (``[actuators.<name>]``), the thruster allocation, then the per-axis force limit;
- state elements (``start(command)``, ``rate(command, state)``, ``output(state)``), in
  the order the delivered command meets them after the command chain: the thrusters'
  lag, then the registered ones;
- measurement elements (``sample(k)`` -> ``(n_eta, n_eta_dot)`` added to what the
  controller sees): the sensors' noise, then the registered ones (``[sensors.<name>]``).

Each tuple follows from the parameters' structure (which elements there are), so it is
static; the numbers inside stay leaves.
"""

from __future__ import annotations

from usvjax.elements.base import (
    CommandElement,
    MeasurementElement,
    StateElement,
    VelocityElement,
    plant_force_elements,
)

__all__ = [
    "plant_force_elements", "velocity_elements", "command_elements", "state_elements",
    "measurement_elements", "channel_of", "prepared", "deliver", "shortfall",
]  # fmt: skip


def deliver(element, tau, V):
    """A command element's ``deliver``: ``deliver(tau, V)`` for one whose class sets
    ``reads_hull = True`` (it depends on the hull's velocity ``V`` through the water, as
    a propeller's thrust on its advance ratio), else ``deliver(tau)``."""
    if getattr(element, "reads_hull", False):
        return element.deliver(tau, V)
    return element.deliver(tau)


def shortfall(element, tau, V):
    """A command element's ``shortfall``, given ``V`` as :func:`deliver` is."""
    if getattr(element, "reads_hull", False):
        return element.shortfall(tau, V)
    return element.shortfall(tau)


def channel_of(element) -> str:
    """The recorded force a force element joins: its ``channel``, ``"d_s"`` by default
    (one of :data:`~usvjax.elements.base.CHANNELS`, checked when the element is given)."""
    return getattr(element, "channel", "d_s")


def prepared(dist):
    """``dist`` with each element's time-invariant terms computed, once per rollout
    (an element's ``prepare()``, where it has one: d_s (47)'s phases' cos and sin).

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return dist._replace(elements=tuple(
        el.prepare() if hasattr(el, "prepare") else el for el in dist.elements))  # fmt: skip


def _of_role(dist, role) -> tuple:
    return tuple(el for el in dist.elements if isinstance(el, role))


def velocity_elements(dist) -> tuple:
    """The velocity elements (the current, if any).

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return _of_role(dist, VelocityElement)


def command_elements(dist) -> tuple:
    """The command elements: the registered ones, the allocation, then the force limit.

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return _of_role(dist, CommandElement)


def state_elements(dist) -> tuple:
    """The state elements: the thrusters' lag, then the registered ones.

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return _of_role(dist, StateElement)


def measurement_elements(dist) -> tuple:
    """The measurement elements: the sensors' noise, then the registered ones.

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return _of_role(dist, MeasurementElement)
