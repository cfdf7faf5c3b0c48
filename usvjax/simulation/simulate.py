"""One validated, jitted rollout: :func:`simulate`.

The convenience for a single run (a notebook cell, a test, ``usvjax reproduce``): every
input is checked at the edge, and the program is compiled once per static
configuration, as one rollout (``make_rollout(..., single=True)``); a history run's
horizon is not part of it (:mod:`usvjax.simulation.blocks`). Batches,
sweeps and tuning build their own programs from :func:`~usvjax.simulation.rollout.make_rollout`.
"""

from __future__ import annotations

import functools
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from usvjax.backend.compile import call_in_turn, jit
from usvjax.controllers import Controller, get_controller
from usvjax.elements.allocation import check_tracking
from usvjax.elements.plant import DisturbanceParams, check_actuator_step, disturbance
from usvjax.guidance.trajectories import Trajectory, get_trajectory
from usvjax.simulation.blocks import HISTORY_BLOCK, carry_like, run_in_blocks
from usvjax.simulation.closed_loop import History
from usvjax.simulation.metrics import Metrics
from usvjax.simulation.modes import Continuous, Sampled, check_grid
from usvjax.simulation.rollout import DIVERGENCE_THRESHOLD, make_rollout
from usvjax.simulation.stability import check_step_size
from usvjax.validation import (
    as_float_array,
    float32_allowed,
    strongly_typed,
)
from usvjax.vessels.hull import VesselParams, cybership2, validate_vessel

__all__ = ["SimulationResult", "simulate", "initial_state"]


class SimulationResult(NamedTuple):
    """What :func:`simulate` returns: the metrics, and the history when asked."""

    metrics: Metrics
    history: History | None


def initial_state(trajectory: Trajectory | str) -> tuple[jnp.ndarray, jnp.ndarray]:
    """(eta0, eta_dot0) of the paper for a trajectory, as arrays.

    Args:
        trajectory: a :class:`~usvjax.guidance.trajectories.Trajectory` or its name.
    """
    trajectory = get_trajectory(trajectory)
    # from NumPy arrays: jnp.asarray of a tuple would compile a conversion
    eta0, eta_dot0 = (np.asarray(v, dtype=float) for v in (trajectory.eta0, trajectory.eta_dot0))
    return jnp.asarray(eta0), jnp.asarray(eta_dot0)


def _single(controller, trajectory, dt, t_final, mode, threshold, allow_float32, **kw):
    # one rollout, as simulate runs it: its stages a loop (usvjax.backend.loops_stages)
    return make_rollout(controller, trajectory, dt=dt, t_final=t_final, mode=mode,
                        divergence_threshold=threshold, fusion_boundaries=True,
                        allow_float32=allow_float32, single=True, **kw)  # fmt: skip


@functools.lru_cache(maxsize=64)
def _compiled(controller, trajectory, dt, t_final, mode, ts, threshold, allow_float32,
              traced_horizon=False):  # fmt: skip
    # a metrics-only run's one program per static configuration; the arrays are its
    # arguments (and with traced_horizon the number of periods too)
    return jit(_single(controller, trajectory, dt, t_final, mode, threshold, allow_float32,
                       ts=ts, traced_horizon=traced_horizon))  # fmt: skip


@functools.lru_cache(maxsize=64)
def _block_program(controller, structure, dt, mode, threshold, allow_float32):
    # a history run's one program for every horizon (usvjax.simulation.blocks)
    roll = _single(controller, structure, dt, structure.t_final, mode, threshold, allow_float32,
                   history=True)  # fmt: skip
    return jit(roll.block), roll.initial_carry


def _initial_vector(value, default, name):
    if value is None:
        return default
    arr = as_float_array(value, name)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 components [x, y, psi], got shape {arr.shape}")
    return jnp.asarray(arr)


def simulate(
    controller: Controller | str = "C4",
    trajectory: Trajectory | str = "SET1",
    *,
    gains: Any = None,
    plant: VesselParams | None = None,
    model: VesselParams | None = None,
    dist: DisturbanceParams | None = None,
    eta0: ArrayLike | None = None,
    eta_dot0: ArrayLike | None = None,
    dt: float = 1e-3,
    t_final: float | None = None,
    mode: str | Continuous | Sampled = "continuous",
    ts: float | None = None,
    history: bool = True,
    check_dt: bool = True,
    allow_float32: bool = False,
    traced_horizon: bool = False,
) -> SimulationResult:
    """Validate the inputs, then run one jitted rollout (with a history, in blocks).

    Args:
        controller: a :class:`~usvjax.controllers.Controller` or its label ("C1"-"C4").
        trajectory: a :class:`~usvjax.guidance.trajectories.Trajectory` or its name.
        gains: the controller's gain pytree; None for the paper's section V values.
        plant: the true vessel (:class:`~usvjax.vessels.hull.VesselParams`); None for the
            ``cybership2`` preset.
        model: the controller's nominal model; None for the plant itself.
        dist: the disturbances (:func:`~usvjax.elements.plant.disturbance`); None for
            both d_m (44)-(46) and d_s (47) on.
        eta0, eta_dot0: the initial pose and earth-frame velocity (3 components each);
            None for the paper's initial state of the trajectory.
        dt, t_final, mode, ts: the grid, as in :func:`make_rollout`.
        history: return the full :data:`History` beside the metrics. A history run
            takes its horizon as a value (in blocks, :mod:`usvjax.simulation.blocks`):
            another ``t_final`` compiles nothing.
        check_dt: refuse a ``dt`` outside RK4's stability region for these gains
            (:func:`check_step_size`).
        allow_float32: without ``jax_enable_x64``, run a controller that declares its
            float32 results inaccurate (``Controller.float32_ok`` false) anyway.
        traced_horizon: make a metrics-only run's horizon a value too, so that another
            ``t_final`` compiles nothing; the run then takes longer (a loop of chunks,
            docs/performance.md): it pays where many horizons are tried.

    Returns:
        :class:`SimulationResult` ``(metrics, history)``; ``history`` is None unless asked.

    Raises:
        ValueError: a bad input, named in one line; :class:`StepSizeError` (a
            ``ValueError``) for a ``dt`` outside RK4's stability region.

    >>> import usvjax
    >>> res = usvjax.simulate("C2", "SET1", dt=1e-2, t_final=2.0)
    >>> bool(res.metrics.diverged)
    False
    """
    controller = get_controller(controller)
    trajectory = get_trajectory(trajectory)
    float32_allowed(controller, allow_float32)
    gains = controller.default_gains() if gains is None else controller.validate_gains(gains)
    plant = cybership2() if plant is None else validate_vessel(plant, "plant")
    model = plant if model is None else validate_vessel(model, "model")
    dist = disturbance() if dist is None else dist
    if not isinstance(dist, DisturbanceParams):
        raise ValueError(f"dist must be DisturbanceParams, got {type(dist).__name__}")
    dist.check_finite("disturbance.")
    check_tracking(dist)
    d_eta0, d_eta_dot0 = initial_state(trajectory)
    eta0 = _initial_vector(eta0, d_eta0, "eta0")
    eta_dot0 = _initial_vector(eta_dot0, d_eta_dot0, "eta_dot0")
    explicit = t_final is not None
    t_final = trajectory.t_final if t_final is None else t_final
    mode = check_grid(dt, t_final, mode, ts, explicit)
    t_final = float(t_final)
    if check_dt:
        check_step_size(controller, trajectory, gains, model, dt, mode)
    check_actuator_step(dist, dt)
    structure = trajectory.structure()  # its numbers are arguments (trajectory.values())
    n_periods, _ = mode.periods(t_final, float(dt))
    # a weakly typed value (25.0 where the preset holds a float64 array) would compile
    # the same structure again
    args = strongly_typed((gains, plant, model, dist, eta0, eta_dot0, trajectory.values()))
    if history:  # in blocks: every horizon one program (usvjax.simulation.blocks)
        structure = structure.with_horizon(HISTORY_BLOCK * mode.period_length(float(dt)))
        block, initial_carry = _block_program(controller, structure, float(dt), mode,
                                              DIVERGENCE_THRESHOLD, allow_float32)  # fmt: skip
        carry = carry_like(initial_carry, initial_carry, *args)
        metrics, hist = run_in_blocks(block, args, carry, n_periods)
        # on the device, as the program's outputs are (a transfer compiles nothing)
        return SimulationResult(metrics, jax.tree_util.tree_map(jax.device_put, hist))
    if traced_horizon:  # the horizon is a value: one program for every t_final
        # the smallest horizon the grid and a delay allow stands in for it in the key
        periods = 1 + getattr(mode, "delay", 0)
        structure = structure.with_horizon(periods * mode.period_length(float(dt)))
        explicit = True
    elif explicit:  # the trajectory's own horizon (a path's length) is then not read
        structure = structure.with_horizon(t_final)
    fn = _compiled(
        controller,
        structure,
        float(dt),
        structure.t_final if explicit else None,
        mode,
        None,
        DIVERGENCE_THRESHOLD,
        allow_float32,
        traced_horizon,
    )
    return SimulationResult(call_in_turn(fn, *args, np.int32(n_periods) if traced_horizon
                                         else None), None)  # fmt: skip
