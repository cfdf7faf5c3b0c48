"""Plant elements: what an element is, what it is given, and the registry of kinds.

An element is one thing of the sea or of the ship that acts on the plant beside the
paper's d_m (44)-(46) and d_s (47). Its parameters are a pytree (a ``NamedTuple``) whose
numbers are leaves, so a sweep batches them and editing one compiles nothing; its method
``earth_force(x)`` gives the earth-frame force and moment it puts on the hull at one
evaluation of the right-hand side, from the :class:`PlantInputs` ``x``. The closed loop
folds every element's force into d_s (:func:`plant_force_elements`); it has no branch of
its own for any of them.

An element plays one of five roles, told by the methods it has: a force element
``earth_force(x)`` (:class:`ForceElement`), a command element ``deliver(tau)`` and
``shortfall(tau)`` (:class:`CommandElement`: it transforms the controller's command
before the thruster allocation and the force limit), a state element ``start(command)``,
``rate(command, state)`` and ``output(state)`` (:class:`StateElement`: actuator dynamics
after the command chain, its state carried by the loop and integrated with the plant),
a measurement element ``sample(k) -> (n_eta, n_eta_dot)``
(:class:`MeasurementElement`: added to what the controller sees at period k, after the
sensors' noise), or a velocity element ``earth_velocity(t)`` (:class:`VelocityElement`:
the water's motion, as the current's). The built-in elements (d_m (44)-(46) and d_s
(47), the sea, the wind, the current, the thrusters' lag and allocation, the force
limit, the sensors' noise) play the same roles; a rollout's elements are one tuple
(:mod:`usvjax.elements.plant`).

A kind of element is an :class:`ElementKind` in :data:`ELEMENTS`: its name is its
scenario table ``[<section>.<name>]`` (section ``environment``, ``actuators`` or
``sensors``), its ``keys`` the keys that table may hold, and
``build(table, context)`` turns the table into the parameters, checking every key (the
one place its settings are validated). A package adds a kind without code run by the
user through the entry-point group ``usvjax.elements``::

    [project.entry-points."usvjax.elements"]
    my_force = "my_package:MY_FORCE_KIND"
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Protocol, runtime_checkable

from usvjax.config.schema import TABLES
from usvjax.registry import Registry
from usvjax.vec3 import Vec3

__all__ = [
    "PlantInputs", "ForceElement", "CommandElement", "StateElement", "MeasurementElement",
    "VelocityElement", "ElementContext", "CHANNELS",
    "ElementKind", "ELEMENTS", "SECTIONS", "register_element", "get_element",
    "check_elements", "plant_force_elements", "BUILT_IN_TABLES", "element_tables",
    "elements_from_environment", "elements_of_section", "section_kinds",
]  # fmt: skip


class PlantInputs(NamedTuple):
    """What an element sees at one evaluation of the plant's right-hand side.

    Attributes:
        t: the time [s].
        e, e_dot: the tracking error ``eta - eta_d`` and its rate (20), Vec3s; the pose
            is ``ref.eta_d + e``, the ground velocity ``ref.eta_d_dot + e_dot``.
        ref: the reference at ``t`` (:class:`~usvjax.guidance.trajectories.Reference`).
        ctx: the evaluation's :class:`~usvjax.backend.StepContext` (its ``heading``
            gives R(psi)'s cos and sin, shared with the rest of the step).
        dist: the rollout's :class:`~usvjax.elements.plant.DisturbanceParams` (an element
            that works on another one's output, as wave drift on the sea, reads it here,
            so a sweep that varies the sea varies both).
    """

    t: Any
    e: Vec3
    e_dot: Vec3
    ref: Any
    ctx: Any
    dist: Any


@runtime_checkable
class ForceElement(Protocol):
    """An element that puts a force on the plant: ``earth_force(x) -> Vec3``, earth
    frame [N, N, N m], added to d_s (47) on the right of (7)."""

    def earth_force(self, x: PlantInputs) -> Vec3: ...


@runtime_checkable
class CommandElement(Protocol):
    """An element between the controller and the thrusters: ``deliver(tau) -> Vec3`` the
    body-frame command it passes on, ``shortfall(tau) -> Vec3`` per axis 1 where it cannot
    pass ``tau`` on, else 0. One whose class sets ``reads_hull = True`` is given the
    hull's body velocity through the water too, ``deliver(tau, V)`` and
    ``shortfall(tau, V)`` (a propeller whose thrust depends on its advance ratio,
    :mod:`usvjax.elements.kt_propellers`)."""

    def deliver(self, tau) -> Vec3: ...

    def shortfall(self, tau) -> Vec3: ...


@runtime_checkable
class StateElement(Protocol):
    """An element with a state of its own between the command chain and the hull (the
    thrusters' lag, :class:`~usvjax.elements.actuators.ThrusterLag`): ``start(command)``
    its state at t = 0 for the command then, ``rate(command, state)`` the state's rate
    (integrated by RK4 with the plant), ``output(state) -> Vec3`` the body-frame force and
    moment it passes on (to the next state element, or to the hull)."""

    def start(self, command): ...

    def rate(self, command, state): ...

    def output(self, state) -> Vec3: ...


@runtime_checkable
class MeasurementElement(Protocol):
    """An element between the plant and the controller: ``sample(k) -> (n_eta,
    n_eta_dot)``, earth-frame Vec3s added to the pose and velocity the controller sees at
    period ``k``."""

    def sample(self, k) -> tuple[Vec3, Vec3]: ...


@runtime_checkable
class VelocityElement(Protocol):
    """An element that moves the water: ``earth_velocity(t) -> Vec3``, added to the
    hull's velocity through the water to give its ground velocity (the current,
    :class:`~usvjax.elements.current.Current`)."""

    def earth_velocity(self, t) -> Vec3: ...


#: The recorded forces a force element's ``channel`` may name: d_m (44)-(46)'s, and
#: ``d_s``, (47) with every other environmental force (the default).
CHANNELS = ("d_m", "d_s")

#: The scenario sections a registered kind's table may sit in.
SECTIONS = ("environment", "actuators", "sensors")
_ROLES = (ForceElement, CommandElement, StateElement, MeasurementElement, VelocityElement)


class ElementContext(NamedTuple):
    """What an element's ``build`` may read beside its own table.

    Attributes:
        preset: the vessel preset's name (defaults such as the hull's size).
        plant: the true vessel's :class:`~usvjax.vessels.hull.VesselParams`.
        waves: the scenario's realised sea (:class:`~usvjax.elements.waves.WaveParams`) or None.
    """

    preset: str
    plant: Any
    waves: Any = None


@dataclass(frozen=True)
class ElementKind:
    """A registered kind of element.

    Attributes:
        name: its name and scenario table, ``[<section>.<name>]``.
        keys: the keys its table may hold.
        build: ``(table, context) -> element``: checks every key of ``table`` (a dict
            holding only ``keys``) and returns the element's parameters; a bad value is
            a ``ValueError`` naming the key.
        summary: one line for listings.
        keys_doc: ``{key: meaning, unit, default, range}`` for the format page.
        section: ``"environment"`` (a force of the sea or the air), ``"actuators"`` (a
            command or a state element) or ``"sensors"`` (a measurement element): where
            its table is.
    """

    name: str
    keys: frozenset
    build: Callable[[dict, ElementContext], Any]
    summary: str = ""
    keys_doc: dict = field(default_factory=dict)
    section: str = "environment"

    def __post_init__(self):
        if self.section not in SECTIONS:
            raise ValueError(f"element kind {self.name!r}: section must be one of "
                             f"{SECTIONS}, got {self.section!r}")  # fmt: skip

    def from_table(self, table, context: ElementContext):
        """The element of the scenario table ``table``, every key checked."""
        where = f"[{self.section}.{self.name}]"
        if not isinstance(table, dict):
            raise ValueError(f"{where} must be a table, got {table!r}")
        unknown = sorted(set(table) - set(self.keys))
        if unknown:
            raise ValueError(f"unknown key(s) {unknown} in {where}; known: {sorted(self.keys)}")
        element = self.build(table, context)
        check_elements((element,))
        return element


ELEMENTS: Registry[ElementKind] = Registry("element", "usvjax.elements", ElementKind)


def register_element(kind: ElementKind, *, replace: bool = False) -> ElementKind:
    """Add a kind of element under its name (:class:`ElementKind`)."""
    return ELEMENTS.register(kind.name, kind, replace=replace)


def get_element(name: str) -> ElementKind:
    """The registered kind ``name`` (``ValueError`` naming the known ones otherwise)."""
    return ELEMENTS.lookup(name)


def check_elements(elements) -> tuple:
    """``elements`` as a tuple, each checked to play one role (module docstring).

    Args:
        elements: an iterable of element parameters.
    """
    elements = tuple(elements)
    for el in elements:
        roles = [r for r in _ROLES if isinstance(el, r)]
        if len(roles) != 1 or not isinstance(el, tuple):
            raise ValueError("an element must be a NamedTuple with one of earth_force(x), "
                             "deliver(tau) and shortfall(tau), start(command), "
                             "rate(command, state) and output(state), sample(k), or "
                             "earth_velocity(t); got "
                             f"{type(el).__name__}")  # fmt: skip
        channel = getattr(el, "channel", "d_s")
        if isinstance(el, ForceElement) and channel not in CHANNELS:
            raise ValueError(f"{type(el).__name__}.channel must be one of {CHANNELS} (the "
                             f"recorded force it joins), got {channel!r}")  # fmt: skip
    return elements


def plant_force_elements(dist) -> tuple:
    """The force elements of a rollout, in the order their forces are summed (the
    elements' layout, :mod:`usvjax.elements.plant`: d_m (44)-(46), d_s (47), the sea's
    first-order force, the wind's load, then the registered ones).

    Args:
        dist: the :class:`~usvjax.elements.plant.DisturbanceParams`.
    """
    return tuple(el for el in dist.elements if isinstance(el, ForceElement))


#: The ``[environment.*]`` tables that are not registered elements: those of the schema
#: (:mod:`usvjax.config.schema`; their parsers are :mod:`usvjax.config.environment`'s).
BUILT_IN_TABLES = tuple(t.split(".", 1)[1] for t in TABLES if t.startswith("environment."))


def element_tables(env: dict) -> list[str]:
    """The names of ``env``'s tables that are registered elements, in the file's order;
    a table that is neither built in nor registered is refused, naming the known ones.

    Args:
        env: a scenario's ``[environment]`` table.
    """
    names = [name for name in env if name not in BUILT_IN_TABLES]
    known = sorted(BUILT_IN_TABLES) + sorted(ELEMENTS)
    registered = {k.casefold() for k in ELEMENTS}
    for name in names:
        if name.casefold() not in registered:
            raise ValueError(f"[environment] has no table [environment.{name}]; known: "
                             f"{[f'[environment.{k}]' for k in known]}")  # fmt: skip
    return names


def elements_from_environment(env: dict, context: ElementContext) -> tuple:
    """The elements of ``env``'s registered tables, each built and checked once.

    Args:
        env: a scenario's ``[environment]`` table.
        context: what their ``build`` may read (:class:`ElementContext`).
    """
    kinds = [get_element(name) for name in element_tables(env)]
    for kind in kinds:
        if kind.section != "environment":
            raise ValueError(f"[environment.{kind.name}]: the element {kind.name!r} sits in "
                             f"[{kind.section}.{kind.name}]")  # fmt: skip
    return tuple(kind.from_table(env[kind.name], context) for kind in kinds)


def section_kinds(section: str) -> dict:
    """``{name (case-folded): kind}`` of the registered kinds whose table sits in
    ``[section]``."""
    return {name.casefold(): kind for name, kind in ELEMENTS.items() if kind.section == section}


def elements_of_section(table: dict, section: str, context: ElementContext) -> tuple:
    """The elements of the registered sub-tables of ``[actuators]`` or ``[sensors]``
    (``[actuators.<name>]``), in the file's order, each built and checked once.

    Args:
        table: the section's table.
        section: ``"actuators"`` or ``"sensors"``.
        context: what their ``build`` may read.
    """
    kinds = section_kinds(section)
    return tuple(kinds[name.casefold()].from_table(value, context)
                 for name, value in table.items() if name.casefold() in kinds)  # fmt: skip
