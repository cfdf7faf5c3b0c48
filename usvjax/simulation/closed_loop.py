"""The closed loop of docs/design.md section 7: plant (7), controller law, disturbances (44)-(47).

The loop's state is in error coordinates: the pose enters as the tracking error
``e = eta - eta_d`` (20), the velocity as the body velocity V, and the reference is
evaluated analytically at every stage. Why: tracking errors are ~1e-4 m where positions
are tens of metres, and float32 resolves a position of 50 m only to 4e-6 m, so a state
of absolute positions loses the error to rounding in every RK4 update (float32 C3/C4
MIAC was off by up to 85 %). Carried as itself, e keeps float32's full relative
precision. The rates are derived without cancellation of large parts::

    eta     = eta_d + e                         psi = psi_d + e_psi, only for R(psi)
    eta_dot = R(psi) V                          (5), O(1) m/s, no cancellation
    e_dot   = eta_dot - eta_d_dot               the integrated rate of the state e

``e_dot`` is a difference of two O(1) velocities: its absolute rounding is that of a
velocity (6e-8 m/s in float32), which the loop's feedback turns into a position error
of order 6e-8 / K m, three orders below the errors measured. V is O(1) and needs no
shift. d_m (44)-(46) is a function of (e, e_dot) and of the reference alone, so it is
evaluated from the errors directly; d_s (47) depends on time only. The plant's absolute
pose ``eta_d + e`` is formed only for the history.

:class:`ClosedLoop` bundles what one rollout integrates (controller, reference, gains,
true plant, nominal model, disturbances) and gives the right-hand sides the modes step:
:meth:`ClosedLoop.rhs` for the whole loop (continuous mode), :meth:`ClosedLoop.plant_rhs`
with the control held (sampled mode), :meth:`ClosedLoop.sample` for the controller alone.
Every evaluation gets a :class:`~usvjax.backend.StepContext` from
:meth:`ClosedLoop.context`; the performance devices stay behind it.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp

from usvjax.backend.context import GENERIC, PLAIN, StepContext, loops_stages
from usvjax.backend.once import traced_once
from usvjax.controllers.base import Controller
from usvjax.elements import PlantInputs
from usvjax.elements.of_disturbance import (
    channel_of,
    command_elements,
    deliver,
    measurement_elements,
    plant_force_elements,
    prepared,
    shortfall,
    state_elements,
    velocity_elements,
)
from usvjax.elements.plant import DisturbanceParams
from usvjax.guidance.trajectories import Trajectory
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.hull import VesselParams, body_acceleration

__all__ = [
    "LoopState", "StepOutput", "History", "ClosedLoop", "closed_loop_rhs",
    "initial_loop_state", "split_per_axis_gains",
]  # fmt: skip


class LoopState(NamedTuple):
    """Closed-loop state: tracking error e = eta - eta_d (20), plant body velocity V
    (Vec3s), controller state (module docstring: why the error and not the pose), the
    states of the state elements, one per element (the thrusters' delivered force tau_a,
    :mod:`usvjax.elements.actuators`), ``()`` without; in sampled mode with a
    measurement delay of d samples, the d last measurements ``(e, e_dot)``, each leaf
    with a leading axis of d slots (a ring, :class:`~usvjax.simulation.modes.Sampled`),
    else ``()``."""

    e: Vec3
    V: Vec3
    ctrl: Any
    act: Any = ()
    meas: Any = ()


class StepOutput(NamedTuple):
    """Everything recorded at one grid point (all earth frame except ``tau``).

    Inside a rollout each field is a Vec3; in a returned :data:`History` each is an
    ``(N + 1, 3)`` array (time first, then the axis). ``estimates`` is the controller's
    own pytree of estimates (:class:`~usvjax.controllers.ControllerOutput`), for C3/C4
    ``{"d_s_hat": ..., "d_m_hat": ...}``.
    """

    t: jnp.ndarray
    eta: jnp.ndarray
    eta_dot: jnp.ndarray
    eta_d: jnp.ndarray
    e: jnp.ndarray
    tau: jnp.ndarray
    d_s: jnp.ndarray
    d_m: jnp.ndarray
    estimates: Any
    tau_delivered: jnp.ndarray = None  # what the actuators deliver (= tau without limits)


History = StepOutput  # with a leading time axis

#: The evaluations the modes make of a loop (:meth:`ClosedLoop.once`).
EVALUATIONS = ("rhs", "plant_rhs", "sample", "sample_record")


def initial_loop_state(
    controller: Controller, gains, model, ref0, eta0, eta_dot0, current=None
) -> LoopState:
    """The closed loop's state at t = 0: ``eta0 - eta_d(0)``, ``R^T eta_dot0``, controller state.

    Args:
        controller: the controller (its ``init`` gives the controller state).
        gains: its gains.
        model: the controller's nominal vessel.
        ref0: the reference at t = 0.
        eta0, eta_dot0: the initial pose and earth-frame (ground) velocity.
        current: None, or the earth-frame current: V is then relative to the water,
            ``R^T (eta_dot0 - v_c)``.
    """
    eta0, eta_dot0 = as_vec3(eta0), as_vec3(eta_dot0)
    ctrl0 = controller.init(gains, model, ref0, eta0, eta_dot0)
    through_water = eta_dot0 if current is None else eta_dot0 - Vec3.of(current)
    return LoopState(eta0 - ref0.eta_d, PLAIN.heading(eta0.psi).to_body(through_water), ctrl0)


def split_per_axis_gains(gains):
    """Every per-axis ``(3,)`` gain as a :class:`Vec3` of its components, split once.

    The laws use a per-axis gain only componentwise, and a ``Vec3`` gain gives the same
    numbers. Split before the scan, not inside the step: under ``vmap`` a ``(3,)`` gain
    is a strided ``(batch, 3)`` array, and in reverse mode the cotangent of each in-step
    slice of it is a pad into that array, summed over every use. Split, each component's
    cotangent is a contiguous ``(batch,)`` sum, padded back once after the scan.
    """
    return jax.tree_util.tree_map(lambda g: Vec3.of(g) if jnp.shape(g) == (3,) else g, gains)


class ClosedLoop(NamedTuple):
    """One rollout's closed loop. The plant integrates (7) with the true ``plant``; the
    controller sees only ``model`` (the nominal M0, C0, D0 of (12)).

    Attributes:
        controller, trajectory: the law and the reference.
        gains: the controller's gains (per-axis gains split, :func:`split_per_axis_gains`).
        plant, model: the true vessel and the controller's nominal one.
        dist: the rollout's elements (:class:`~usvjax.elements.plant.DisturbanceParams`).
        boundaries: give each evaluation a context with sharing on (batched rollouts on
            XLA:CPU) or :data:`~usvjax.backend.PLAIN`.
        devices: ``"cpu"`` (the XLA:CPU devices) or ``"generic"`` (the plain
            formulation, :data:`~usvjax.backend.GENERIC`); see
            :func:`~usvjax.backend.devices_for`.
        single: a single rollout, not ``vmap``-ed over a batch (how RK4 runs its stages,
            :func:`~usvjax.backend.loops_stages`).
        noise_now: this period's measurement noise (:meth:`at_period`).
        traced: the evaluations as functions traced once per rollout (:meth:`once`).
    """

    controller: Controller
    trajectory: Trajectory
    gains: Any
    plant: VesselParams
    model: VesselParams
    dist: DisturbanceParams
    boundaries: bool = True
    devices: str = "cpu"
    single: bool = False
    noise_now: Any = None  # one (n_eta, n_eta_dot) per measurement element
    traced: Any = None

    @classmethod
    def build(
        cls, controller, trajectory, gains, plant, model, dist, boundaries=True, devices="cpu",
        single=False,
    ):  # fmt: skip
        """The loop, with its time-invariant terms computed (call it outside the scan)."""
        loop = cls(controller, trajectory, gains, plant, model, prepared(dist), boundaries,
                   devices, single)  # fmt: skip
        traced = traced_once(lambda noise: loop._replace(noise_now=noise), EVALUATIONS)
        return loop._replace(traced=traced)

    def once(self, name: str):
        """The evaluation ``name`` (one of :data:`EVALUATIONS`) as a function traced once
        per rollout (:mod:`usvjax.backend.once`), this period's noise its argument; the
        method itself for a loop not made by :meth:`build`."""
        if self.traced is None:
            return getattr(self, name)
        return functools.partial(self.traced[name], self.noise_now)

    def at_period(self, k) -> ClosedLoop:
        """The loop of period ``k``: with that period's measurement noise, one
        ``(n_eta, n_eta_dot)`` per measurement element (:mod:`usvjax.elements`)."""
        elements = measurement_elements(self.dist)
        if not elements:
            return self
        return self._replace(noise_now=tuple(el.sample(k) for el in elements))

    def measured(self, e, e_dot):
        """What the controller sees of ``(e, e_dot)``: with this period's noise."""
        for n_eta, n_eta_dot in self.noise_now or ():
            e, e_dot = e + n_eta, e_dot + n_eta_dot
        return e, e_dot

    @property
    def loops_stages(self) -> bool:
        """Whether RK4 evaluates its stages in a loop (:func:`usvjax.backend.loops_stages`)."""
        return loops_stages(self.devices, self.boundaries, self.single)

    def context(self, t) -> StepContext:
        """The context of an evaluation at time ``t``."""
        if self.devices == "generic":
            return GENERIC
        return StepContext(t) if self.boundaries else PLAIN

    def plant_forces(self, t, e, e_dot, ref, ctx: StepContext):
        """The force elements' earth-frame forces on the plant, summed in their order by
        the recorded force each joins (:func:`~usvjax.elements.of_disturbance.channel_of`):
        ``d_m`` (44)-(46), and ``d_s``, (47) with the sea's, the wind's and the registered
        elements' forces; zero where none joins one (path following has no d_m)."""
        x = PlantInputs(t, e, e_dot, ref, ctx, self.dist)
        sums = {"d_m": None, "d_s": None}
        for element in plant_force_elements(self.dist):
            force, channel = element.earth_force(x), channel_of(element)
            sums[channel] = force if sums[channel] is None else sums[channel] + force
        zero = jnp.zeros_like(as_vec3(e).x)
        return tuple(Vec3(zero, zero, zero) if f is None else f for f in sums.values())

    def kinematics(self, t, ref, e, V, ctx: StepContext):
        """The heading R(psi_d + e_psi), ``eta_dot = R V`` (5) and ``e_dot`` (module docstring).

        With velocity elements (a current), V is the velocity relative to the water and
        the ground velocity is ``R V`` plus theirs (:mod:`usvjax.elements.current`)."""
        heading = ctx.heading(ref.eta_d.psi + e.psi)
        eta_dot = heading.to_earth(V)
        for element in velocity_elements(self.dist):
            eta_dot = eta_dot + element.earth_velocity(t)
        return heading, eta_dot, eta_dot - ref.eta_d_dot

    def delivered(self, tau, V):
        """The force and moment the actuators deliver of the commanded ``tau`` with the
        hull at the velocity ``V`` through the water: through each command element in
        turn (the thruster allocation, the per-axis limit; one that reads the hull,
        :func:`~usvjax.elements.of_disturbance.deliver`, gets ``V``)."""
        for element in command_elements(self.dist):
            tau = deliver(element, tau, V)
        return tau

    def saturated(self, tau, V):
        """Per axis 1 where the actuators cannot deliver the command ``tau``, else 0, or
        None without command elements: the last element's shortfall (the per-axis limit
        when there is one, else the allocation's). The command, not the delivered force,
        is compared: with thruster lag the delivered force is short while it builds up,
        which is not saturation."""
        chain = command_elements(self.dist)
        return shortfall(chain[-1], as_vec3(tau), V) if chain else None

    def with_actuator_state(self, y: LoopState) -> LoopState:
        """``y`` with each state element started (``start``) at the command it meets at
        ``y``'s time 0 (the saturated command, then each one's output in turn)."""
        chain = state_elements(self.dist)
        if not chain:
            return y
        command = self.delivered(self.at_period(0).sample(jnp.zeros_like(y.e.x), y)[0].tau,
                                 y.V)  # fmt: skip
        states = []
        for element in chain:
            states.append(element.start(command))
            command = element.output(states[-1])
        return y._replace(act=tuple(states))

    def on_hull(self, tau, act, V):
        """The force and moment that reach the hull at the velocity ``V`` for the command
        ``tau`` and the state elements' states ``act``: the command chain's output, or
        the last state element's."""
        chain = state_elements(self.dist)
        return chain[-1].output(act[-1]) if chain else self.delivered(tau, V)

    def actuator_rate(self, tau, act, V):
        """The state elements' rates for the command ``tau`` (``()`` without): each
        meets the output of the one before it, the first the command chain's."""
        chain = state_elements(self.dist)
        if not chain:
            return ()
        command, rates = self.delivered(tau, V), []
        for element, state in zip(chain, act, strict=True):
            rates.append(element.rate(command, state))
            command = element.output(state)
        return tuple(rates)

    def rate_seen(self, heading, V, ref, e_dot):
        """The ``e_dot`` the law measures: the ground velocity's error, or with a
        controller that measures through the water (``Controller.velocity``) ``R V``
        less the reference's rate."""
        if self.controller.velocity == "ground":
            return e_dot
        return heading.to_earth(V) - ref.eta_d_dot

    def measurement(self, t, y: LoopState):
        """``(e, e_dot)`` as the law measures them now, without noise (what a delayed
        measurement stores, :class:`~usvjax.simulation.modes.Sampled`)."""
        ctx = self.context(t)
        ref = self.trajectory(t)
        heading, _, e_dot = self.kinematics(t, ref, y.e, y.V, ctx)
        return y.e, self.rate_seen(heading, y.V, ref, e_dot)

    def scored(self, t, ctrl, e):
        """The errors the metrics and the guard take: ``e``, or the controller's
        ``score`` of them (``Controller.score``)."""
        score = self.controller.score
        return e if score is None else score(self.gains, ctrl, e, t)

    def after_period(self, ctrl, e):
        """The controller's state after a period's discrete update (``Controller.jump``)."""
        jump = self.controller.jump
        return ctrl if jump is None else jump(self.gains, ctrl, e)

    def record(self, t, y: LoopState, eta_dot, ref, out, d_m, d_s, tau_delivered) -> StepOutput:
        return StepOutput(t, ref.eta_d + y.e, eta_dot, ref.eta_d, self.scored(t, y.ctrl, y.e),
                          out.tau, d_s, d_m, out.estimates, tau_delivered)  # fmt: skip

    def rhs(self, t, y: LoopState):
        """Continuous mode: ``f(t, LoopState) -> (LoopState_dot, StepOutput)``."""
        ctx = self.context(t)
        ref = self.trajectory(t)
        # In reverse mode the cotangents of the stage input (a sum over every use) and of
        # its derivative are formed once.
        y = ctx.share_cotangent(y)
        heading, eta_dot, e_dot = self.kinematics(t, ref, y.e, y.V, ctx)
        seen = self.measured(y.e, self.rate_seen(heading, y.V, ref, e_dot))
        out, ctrl_dot = self.controller.law(ctx, self.gains, self.model, y.ctrl, ref, *seen)
        d_m, d_s = self.plant_forces(t, y.e, e_dot, ref, ctx)
        tau_delivered = self.on_hull(out.tau, y.act, y.V)
        V_dot = body_acceleration(self.plant, heading, y.V, tau_delivered, d_m + d_s)  # (7)
        act_dot = self.actuator_rate(out.tau, y.act, y.V)
        y_dot = ctx.share_cotangent(LoopState(e_dot, V_dot, ctrl_dot, act_dot))
        return y_dot, self.record(t, y, eta_dot, ref, out, d_m, d_s, tau_delivered)

    def plant_rhs(self, t, y, tau):
        """Sampled mode, the plant (and thrusters) with ``tau`` held: ``f(t, (e, V, act), tau)``."""
        ctx = self.context(t)
        ref = self.trajectory(t)
        e, V, act = ctx.share_cotangent(y)  # as in rhs
        heading, _, e_dot = self.kinematics(t, ref, e, V, ctx)
        d_m, d_s = self.plant_forces(t, e, e_dot, ref, ctx)
        tau_delivered = self.on_hull(tau, act, V)
        V_dot = body_acceleration(self.plant, heading, V, tau_delivered, d_m + d_s)
        return (e_dot, V_dot, self.actuator_rate(tau, act, V)), ref

    def sample(self, t, y: LoopState, seen=None):
        """Sampled mode, the controller at a sample: ``(output, state_dot, ref, eta_dot)``.

        ``seen``: None (the controller sees the state now), or the ``(e, e_dot)`` it sees
        instead (a delayed measurement, :class:`~usvjax.simulation.modes.Sampled`); noise is added
        to either."""
        ctx = self.context(t)
        ref = self.trajectory(t)
        heading, eta_dot, e_dot = self.kinematics(t, ref, y.e, y.V, ctx)
        if seen is None:
            seen = (y.e, self.rate_seen(heading, y.V, ref, e_dot))
        e_seen, e_dot_seen = seen
        out, ctrl_dot = self.controller.law(ctx, self.gains, self.model, y.ctrl, ref,
                                            *self.measured(e_seen, e_dot_seen))  # fmt: skip
        return out, ctrl_dot, ref, eta_dot

    def sample_record(self, t, y: LoopState, out, ref, eta_dot) -> StepOutput:
        """The record at a sample of sampled mode."""
        ctx = self.context(t)
        d_m, d_s = self.plant_forces(t, y.e, eta_dot - ref.eta_d_dot, ref, ctx)
        delivered = self.on_hull(out.tau, y.act, y.V)
        return self.record(t, y, eta_dot, ref, out, d_m, d_s, delivered)


def closed_loop_rhs(
    controller: Controller,
    trajectory: Trajectory,
    gains,
    plant: VesselParams,
    model: VesselParams,
    dist: DisturbanceParams,
    fusion_boundaries: bool = True,
):
    """The continuous-mode right-hand side ``f(t, LoopState) -> (LoopState_dot, StepOutput)``.

    Args:
        controller, trajectory: the law and the reference.
        gains: the controller's gains.
        plant: the true vessel of (7).
        model: the controller's nominal vessel (M0, C0, D0 of (12)).
        dist: the disturbances.
        fusion_boundaries: evaluate with sharing on (see :class:`ClosedLoop`).
    """
    loop = ClosedLoop.build(controller, trajectory, gains, plant, model, dist, fusion_boundaries)
    return loop.rhs
