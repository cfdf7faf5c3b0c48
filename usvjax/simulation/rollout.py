"""A rollout as a pure function of arrays: :func:`make_rollout` and the :class:`Rollout`.

The closed loop of docs/design.md section 7 ((7), the controller's law, d_m (44)-(46) and
d_s (47)) integrated by RK4 inside ``lax.scan``. A :class:`Rollout` holds only static
configuration (controller, trajectory, grid, what to record) and is called with array
pytrees (gains, plant, model, disturbance, initial state), so ``jax.jit`` and
``jax.vmap`` compose over it without code changes and a new gain value compiles
nothing. It is an object with attributes rather than a closure with attributes attached,
as equinox modules and optax transformations are: its configuration is inspectable,
hashable and compared by value.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import jax
import jax.numpy as jnp

from usvjax.backend.context import devices_for
from usvjax.controllers import Controller, get_controller
from usvjax.elements.of_disturbance import velocity_elements
from usvjax.guidance.trajectories import Trajectory, get_trajectory
from usvjax.simulation.closed_loop import ClosedLoop, initial_loop_state, split_per_axis_gains
from usvjax.simulation.metrics import Metrics, finish_metrics
from usvjax.simulation.modes import Continuous, Options, Sampled, check_grid
from usvjax.simulation.scan import run_block, run_periods, start_carry
from usvjax.validation import float32_allowed, real
from usvjax.vec3 import Vec3, as_vec3, to_array

__all__ = ["Rollout", "make_rollout", "DIVERGENCE_THRESHOLD"]

#: A tracking error beyond this (m or rad) marks a rollout as diverged.
DIVERGENCE_THRESHOLD = 1e3
#: Periods per inner scan of a traced horizon (at most this many are run past it, idle).
HORIZON_CHUNK = 256


@dataclass(frozen=True)
class Rollout:
    """``rollout(gains, plant, model, dist, eta0, eta_dot0)``: one closed-loop run.

    Build it with :func:`make_rollout`, which validates the configuration.

    Attributes:
        controller, trajectory: the law and the reference.
        mode: :class:`~usvjax.simulation.modes.Continuous` or
            :class:`~usvjax.simulation.modes.Sampled`.
        dt: the RK4 step [s].
        t_final: the horizon [s], on the grid.
        n_steps: periods of the scan (steps of ``dt``, or samples when sampled).
        substeps: RK4 steps per period (``ts / dt``, or 1).
        history, divergence_threshold, abs_smoothing, checkpoint, fusion_boundaries:
            as in :func:`make_rollout`.
        horizon_chunk: with a traced horizon, the periods of each inner scan.
        devices: ``"cpu"`` or ``"generic"``, the performance devices
            (:func:`~usvjax.backend.devices_for`).
        single: as in :func:`make_rollout`.
    """

    controller: Controller
    trajectory: Trajectory
    mode: Continuous | Sampled
    dt: float
    t_final: float
    n_steps: int
    substeps: int
    history: bool = False
    divergence_threshold: float = DIVERGENCE_THRESHOLD
    abs_smoothing: tuple[float, float, float] | None = None
    checkpoint: bool = False
    fusion_boundaries: bool = True
    devices: str = "cpu"
    horizon_chunk: int | None = None
    single: bool = False

    def _loop(self, gains, plant, model, dist, eta0, eta_dot0, trajectory_values, smoothing):
        """The closed loop, its state at t = 0, the scan's options and the smoothing eps."""
        gains = split_per_axis_gains(gains)
        eta0 = as_vec3(jnp.asarray(eta0, dtype=float))
        eta_dot0 = as_vec3(jnp.asarray(eta_dot0, dtype=float))
        dtype = eta0.x.dtype
        trajectory = self.trajectory.bind(trajectory_values)
        ref0 = trajectory(jnp.zeros((), dtype))
        t0 = jnp.zeros((), dtype)
        water = [el.earth_velocity(t0) for el in velocity_elements(dist)]
        current0 = None if not water else sum(water[1:], water[0])
        y0 = initial_loop_state(self.controller, gains, model, ref0, eta0, eta_dot0, current0)
        loop = ClosedLoop.build(
            self.controller, trajectory, gains, plant, model, dist,
            self.fusion_boundaries, self.devices, self.single,
        )  # fmt: skip
        y0 = loop.with_actuator_state(y0)
        eps = self.abs_smoothing
        if smoothing is not None:
            smoothing = jnp.asarray(smoothing, dtype)
            if smoothing.shape != (3,):
                raise ValueError(f"smoothing must be 3 values (one per axis), got shape "
                                 f"{smoothing.shape}")  # fmt: skip
            eps = tuple(smoothing)
        opts = Options(dtype, self.history, self.divergence_threshold, eps, self.checkpoint,
                       self.horizon_chunk)  # fmt: skip
        return loop, y0, opts, eps

    def __call__(self, gains, plant, model, dist, eta0, eta_dot0, trajectory_values=None,
                 n_periods=None, smoothing=None) -> Any:  # fmt: skip
        """Metrics (and with ``history`` the :data:`~usvjax.simulation.closed_loop.History`).

        Args:
            gains: the controller's gain pytree.
            plant: the true vessel (:class:`~usvjax.vessels.hull.VesselParams`).
            model: the controller's nominal vessel.
            dist: :class:`~usvjax.elements.plant.DisturbanceParams`.
            eta0, eta_dot0: the initial pose and earth-frame velocity, (3,) each.
            trajectory_values: None (the trajectory's own numbers), or its
                :meth:`~usvjax.guidance.trajectories.Trajectory.values` for a rollout
                built on its :meth:`~usvjax.guidance.trajectories.Trajectory.structure`:
                a waypoint path's numbers as values, so another path of the same piece
                count compiles nothing.
            n_periods: with ``horizon_chunk`` (a traced horizon), the number of periods
                to run (a value: another horizon compiles nothing); None for ``n_steps``.
            smoothing: None (``abs_smoothing``), or the per-axis eps of
                ``Metrics.smooth_miac`` as values, (3,): another eps compiles nothing.

        Returns:
            :class:`~usvjax.simulation.metrics.Metrics`, or ``(Metrics, History)`` with
            ``history``.
        """
        loop, y0, opts, eps = self._loop(gains, plant, model, dist, eta0, eta_dot0,
                                         trajectory_values, smoothing)  # fmt: skip
        n = self.n_steps
        if self.horizon_chunk is not None and n_periods is not None:
            n = jnp.asarray(n_periods, jnp.int32)
        raw, hist = run_periods(self.mode, loop, y0, self.dt, n, opts)
        metrics: Metrics = finish_metrics(raw, n * self.substeps, eps)
        if not self.history:
            return metrics
        # Vec3 fields of (N + 1,) arrays -> (N + 1, 3) arrays, once, at the end
        hist = jax.tree_util.tree_map(
            lambda v: to_array(v) if isinstance(v, Vec3) else v,
            hist,
            is_leaf=lambda v: isinstance(v, Vec3),
        )
        return metrics, hist

    def initial_carry(self, gains, plant, model, dist, eta0, eta_dot0, trajectory_values=None):
        """The carry of :meth:`block` at t = 0 (its structure for the first call).

        Args:
            gains, plant, model, dist, eta0, eta_dot0, trajectory_values: as in
                :meth:`__call__`.
        """
        loop, y0, opts, _ = self._loop(gains, plant, model, dist, eta0, eta_dot0,
                                       trajectory_values, None)  # fmt: skip
        return start_carry(self.mode, loop, y0, opts)

    def block(self, gains, plant, model, dist, eta0, eta_dot0, trajectory_values, carry, k0, m):
        """Periods ``k0 .. k0 + m - 1`` of a history run, in a block of ``n_steps`` rows:
        the periods are values, so one program serves every horizon
        (:func:`~usvjax.simulation.blocks.run_in_blocks` calls it block by block).

        Args:
            gains, plant, model, dist, eta0, eta_dot0, trajectory_values: as in
                :meth:`__call__`.
            carry: what the block before returned; at ``k0 = 0`` any value of
                :meth:`initial_carry`'s structure (the start takes its place).
            k0, m: the block's first period and its number of periods, ``m <= n_steps``.

        Returns:
            ``(carry, metrics, record0, rows, last)``: the carry after the block, the
            :class:`~usvjax.simulation.metrics.Metrics` of the run up to its end, the
            record at t = 0 (whose structure the rows have, raveled), the block's
            ``(n_steps, width)`` raveled records (the first ``m`` are the run's) and the
            raveled record at the block's end.
        """
        if not self.history:
            raise ValueError("Rollout.block runs a history: build it with history=True")
        loop, y0, opts, eps = self._loop(gains, plant, model, dist, eta0, eta_dot0,
                                         trajectory_values, None)  # fmt: skip
        carry, raw, rows, last = run_block(self.mode, loop, y0, self.dt, carry, k0, m,
                                           self.n_steps, opts)  # fmt: skip
        return carry, finish_metrics(raw, (k0 + m) * self.substeps, eps), raw[1], rows, last


def make_rollout(
    controller: Controller | str,
    trajectory: Trajectory | str,
    *,
    dt: float = 1e-3,
    t_final: float | None = None,
    mode: str | Continuous | Sampled = "continuous",
    ts: float | None = None,
    history: bool = False,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    abs_smoothing: tuple[float, float, float] | None = None,
    checkpoint: bool = False,
    fusion_boundaries: bool = True,
    allow_float32: bool = False,
    backend: str | None = None,
    traced_horizon: bool = False,
    single: bool = False,
) -> Rollout:
    """Build ``rollout(gains, plant, model, disturbance, eta0, eta_dot0)``, pure and unjitted.

    Args:
        controller: a :class:`~usvjax.controllers.Controller` or a registered name.
        trajectory: a :class:`~usvjax.guidance.trajectories.Trajectory` or its name
            ("SET1", "SET2").
        dt: RK4 step [s], > 0; continuous mode needs it inside RK4's stability region
            (:func:`~usvjax.simulation.stability.check_step_size`).
        t_final: horizon [s]; None for the trajectory's own (rounded to the grid). An
            explicit value must be a whole number of steps of ``dt`` (of ``ts`` when
            sampled).
        mode: ``"continuous"`` (the controller inside the right-hand side),
            ``"sampled"`` (the controller at ``t_k = k ts``, tau held in between), or a
            mode object (:class:`~usvjax.simulation.modes.Continuous`,
            :class:`~usvjax.simulation.modes.Sampled`).
        ts: the sample time [s] of ``"sampled"``, a whole multiple of ``dt``.
        history: also return the full :data:`~usvjax.simulation.closed_loop.History`
            (``(N + 1, 3)`` arrays); else metrics only, memory independent of the horizon.
        divergence_threshold: a tracking error beyond this (m or rad), or a non-finite
            state, marks the rollout diverged and freezes its state.
        abs_smoothing: per-axis eps (three numbers > 0) filling ``Metrics.smooth_miac``
            with the differentiable ``sqrt(e^2 + eps^2) - eps``; None for none.
        checkpoint: wrap each step in ``jax.checkpoint``, so reverse mode stores one carry
            (and the divergence guard's flag) per step, not every RK4 stage.
        fusion_boundaries: share each stage's values among their consumers
            (:mod:`usvjax.backend`): on XLA:CPU faster for a ``vmap``-ed batch of 16 or
            more (:func:`~usvjax.backend.boundaries_pay`), slower for a small one, and
            with ``single`` a smaller program for one rollout; the same numbers to
            rounding.
        allow_float32: run a controller whose float32 results are wrong
            (``Controller.float32_ok`` false) without ``jax_enable_x64`` anyway.
        backend: the platform the rollout is built for ("cpu", "gpu", "tpu"), which
            picks its performance devices (:func:`~usvjax.backend.devices_for`); None for
            JAX's default backend.
        traced_horizon: the number of periods is a call argument (``n_periods``), so one
            program serves every horizon; metrics only (a history's horizon is a value
            in :meth:`Rollout.block`), not for reverse mode.
        single: built for one rollout, not to be ``vmap``-ed: on XLA:CPU RK4's stages
            then run as a loop with the boundaries too (:func:`~usvjax.backend.loops_stages`),
            as :func:`~usvjax.simulation.simulate.simulate` takes it. A ``vmap`` of it
            gives the same numbers; for a large batch the inlined stages run faster.

    Returns:
        A :class:`Rollout`; calling it gives :class:`~usvjax.simulation.metrics.Metrics`, or
        ``(Metrics, History)`` with ``history``.

    Raises:
        ValueError: a bad argument, named in one line (before anything is traced).

    >>> import jax, usvjax
    >>> rollout = usvjax.make_rollout("C2", "SET1", dt=1e-2, t_final=1.0)
    >>> g, v = usvjax.pid_gains(), usvjax.cybership2()
    >>> m = jax.jit(rollout)(g, v, v, usvjax.disturbance(), *usvjax.initial_state("SET1"))
    >>> m.miac.shape
    (3,)
    """
    controller = get_controller(controller)
    trajectory = get_trajectory(trajectory)
    float32_allowed(controller, allow_float32)
    explicit = t_final is not None
    t_final = trajectory.t_final if t_final is None else t_final
    mode = check_grid(dt, t_final, mode, ts, explicit)
    t_final = float(t_final)
    n_steps, substeps = mode.periods(t_final, dt)
    real(divergence_threshold, "divergence_threshold", positive=True)
    if traced_horizon and history:
        raise ValueError("traced_horizon runs metrics only: a history's horizon is a value "
                         "in Rollout.block (usvjax.simulate runs it)")  # fmt: skip
    eps = None
    if abs_smoothing is not None:
        if not isinstance(abs_smoothing, (tuple, list)) or len(abs_smoothing) != 3:
            raise ValueError(f"abs_smoothing must be three positive numbers, got {abs_smoothing!r}")
        eps = tuple(real(x, "abs_smoothing", positive=True) for x in abs_smoothing)
    return Rollout(
        controller, trajectory, mode, float(dt), t_final, n_steps, substeps, bool(history),
        float(divergence_threshold), eps, bool(checkpoint), bool(fusion_boundaries),
        devices_for(backend), HORIZON_CHUNK if traced_horizon else None, bool(single),
    )  # fmt: skip
