"""The closed loop as one ODE, integrated by fixed-step RK4 inside ``jax.lax.scan``.

Two modes (DESIGN.md section 7):

- ``"continuous"`` (default): the controller is evaluated inside the right-hand side;
  plant and controller states advance together by RK4 on the grid ``t_k = k dt``,
  ``k = 0..N``, ``N = round(t_final / dt)``.
- ``"sampled"``: at ``t_k = k Ts`` the controller reads (eta, eta_dot) and computes
  ``tau_k`` and its state derivative; ``tau_k`` is held for ``Ts`` while the plant takes
  ``Ts / dt`` RK4 substeps of ``dt``; then the controller state takes one forward-Euler
  step of ``Ts``. Metrics are taken on the fine grid ``j dt``; the history at samples.

:func:`make_rollout` builds a pure function of arrays only (gains, plant, model,
disturbance, initial state), so ``jax.jit`` and ``jax.vmap`` compose over it without code
changes and a new gain value never recompiles. :func:`simulate` is the validated,
jitted convenience for one rollout.
"""

from __future__ import annotations

import functools
import math
import warnings
from typing import Any, NamedTuple

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
from jax.ad_checkpoint import checkpoint_name

from usvjax._fusion import materialize, materialize_cotangent
from usvjax._xla import jit
from usvjax.controllers import Controller, get_controller
from usvjax.disturbances import (
    DisturbanceParams,
    disturbance,
    environmental_force_from_phase_trig,
    modelling_uncertainty,
)
from usvjax.metrics import Metrics, finish_metrics, init_accumulator, update_accumulator
from usvjax.trajectories import Trajectory, get_trajectory
from usvjax.validation import as_float_array, check_fields_finite, float32_allowed, real
from usvjax.vec3 import Vec3, as_vec3, to_array
from usvjax.vessel import Heading, VesselParams, body_acceleration, cybership2, validate_vessel

__all__ = [
    "LoopState", "StepOutput", "History", "SimulationResult", "make_rollout", "simulate",
    "closed_loop_rhs", "rk4_step", "rk4_step_with_breaks", "grid_size", "check_step_size",
    "StepSizeError", "MODES", "closed_loop_eigenvalues", "initial_state", "batch_rollouts",
    "BLOCK_SIZE", "initial_loop_state",
]  # fmt: skip

MODES = ("continuous", "sampled")
#: A tracking error beyond this (m or rad) marks a rollout as diverged.
DIVERGENCE_THRESHOLD = 1e3


class StepSizeError(ValueError):
    """dt is outside RK4's stability region for the closed loop's fastest mode."""


class LoopState(NamedTuple):
    """Closed-loop state: plant pose, plant body velocity (Vec3s), controller state."""

    eta: Vec3
    V: Vec3
    ctrl: Any


def initial_loop_state(controller: Controller, gains, model, ref0, eta0, eta_dot0) -> LoopState:
    """The closed loop's state at t = 0: pose, body velocity ``R^T eta_dot0``, controller state."""
    eta0, eta_dot0 = as_vec3(eta0), as_vec3(eta_dot0)
    ctrl0 = controller.init(gains, model, ref0, eta0, eta_dot0)
    return LoopState(eta0, Heading.of(eta0.z).to_body(eta_dot0), ctrl0)


class StepOutput(NamedTuple):
    """Everything recorded at one grid point (all earth frame except ``tau``).

    Inside a rollout each field is a Vec3; in a returned :data:`History` each is an
    ``(N + 1, 3)`` array (time first, then the axis).
    """

    t: jnp.ndarray
    eta: jnp.ndarray
    eta_dot: jnp.ndarray
    eta_d: jnp.ndarray
    e: jnp.ndarray
    tau: jnp.ndarray
    d_s: jnp.ndarray
    d_s_hat: jnp.ndarray
    d_m: jnp.ndarray
    d_m_hat: jnp.ndarray


History = StepOutput  # with a leading time axis


class SimulationResult(NamedTuple):
    metrics: Metrics
    history: History | None


def rk4_step(f, t, y, dt):
    """One classical RK4 step of ``dy/dt = f(t, y)[0]``; returns (y_next, aux at (t, y))."""
    k1, aux = f(t, y)

    def stage(y0, k, c):
        return jax.tree_util.tree_map(lambda a, b: a + c * b, y0, k)

    k2, _ = f(t + 0.5 * dt, stage(y, k1, 0.5 * dt))
    k3, _ = f(t + 0.5 * dt, stage(y, k2, 0.5 * dt))
    k4, _ = f(t + dt, stage(y, k3, dt))
    y_next = jax.tree_util.tree_map(
        lambda y0, a, b, c, d: y0 + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + d), y, k1, k2, k3, k4
    )
    return y_next, aux


def rk4_step_with_breaks(f, t, y, dt, breakpoints: tuple[float, ...] = ()):
    """RK4 step that splits at a breakpoint of the right-hand side inside (t, t + dt).

    SET2's reference changes its heading rate and acceleration at its joints, which fall
    between grid points (T2 = 10 + 5 pi is irrational). Stepping across such a jump costs
    RK4 its order; splitting there keeps RK4's order. The grid (and so every metric) is
    unchanged. A part that starts at a joint starts just right of it, so that its first
    stage sees the new piece: this holds for the second part of a split step and for a
    step whose grid point is the joint (SET2's T1 = 10 is one at dt = 1e-3), whose first
    stage would otherwise use the old piece's acceleration and cost RK4 its order
    (measured against ``solve_ivp``: C2 on SET2 past T1 was first order, 8.7e-6 relative
    at dt = 1e-3, and is 3e-12 with it). ``t`` is the same for every member of a batch,
    so under ``vmap`` the ``lax.cond`` stays a real branch.
    """
    if not breakpoints:
        return rk4_step(f, t, y, dt)
    bps = jnp.asarray(breakpoints, dtype=jnp.result_type(t))
    inf = jnp.asarray(jnp.inf, bps.dtype)
    t0 = jnp.where(jnp.any(bps == t), jnp.nextafter(t, inf), t)
    inside = (bps > t) & (bps < t + dt)
    split = jnp.any(inside)
    b = jnp.min(jnp.where(inside, bps, jnp.inf))
    b_right = jnp.nextafter(b, inf)
    # One RK4 body in a loop of one or two parts (not a cond of two copies): the
    # compiled program stays small.
    starts = jnp.stack([t0, jnp.where(split, b_right, t + dt)])
    ends = jnp.stack([jnp.where(split, b, t + dt), t + dt])
    _, aux0 = jax.eval_shape(f, t, y)
    aux0 = jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), aux0)

    def part(i, carry):
        y, aux = carry
        y_next, aux_i = rk4_step(f, starts[i], y, ends[i] - starts[i])
        aux = jax.tree_util.tree_map(lambda a, b: jnp.where(i == 0, b, a), aux, aux_i)
        return y_next, aux

    return jax.lax.fori_loop(0, jnp.where(split, 2, 1), part, (y, aux0))


def _reference_and_token(trajectory, t, boundaries: bool):
    """The reference at t, and the fusion-boundary token (t, or None when they are off)."""
    token = t if boundaries else None
    return trajectory(t)._replace(t=token), token


def _plant_forces_fn(dist: DisturbanceParams):
    """d_m (44)-(46) and d_s (47) of the plant; build outside the scan (phase trig once)."""
    cos_phase, sin_phase = jnp.cos(dist.ds_phase), jnp.sin(dist.ds_phase)

    def forces(t, eta, eta_dot, ref):
        # d_m's six batched sin/cos are computed once (usvjax._fusion)
        d_m = materialize(modelling_uncertainty(eta, eta_dot, ref, dist.dm_scale), ref.t)
        d_s = environmental_force_from_phase_trig(t, dist.ds_scale, cos_phase, sin_phase)
        return d_m, d_s

    return forces


def _step_record(t, y, eta_dot, ref, out, d_m, d_s) -> StepOutput:
    return StepOutput(
        t, y.eta, eta_dot, ref.eta_d, y.eta - ref.eta_d, out.tau, d_s, out.d_s_hat, d_m, out.d_m_hat
    )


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

    The plant integrates (7) with the true ``plant`` parameters; the controller sees
    only ``model`` (the nominal M0, C0, D0 of (12)). ``fusion_boundaries``: see
    :func:`make_rollout`.
    """
    plant_forces = _plant_forces_fn(dist)

    def f(t, y: LoopState):
        ref, token = _reference_and_token(trajectory, t, fusion_boundaries)
        # In reverse mode the cotangents of the stage input (a sum over every use) and of
        # its derivative are formed once; fused into each consumer they were recomputed
        # there (usvjax._fusion).
        y = materialize_cotangent(y, token)
        heading = Heading.of(y.eta.z, token)
        eta_dot = heading.to_earth(y.V)
        out, ctrl_dot = controller.law(gains, model, y.ctrl, ref, y.eta, eta_dot)
        d_m, d_s = plant_forces(t, y.eta, eta_dot, ref)
        V_dot = body_acceleration(plant, heading, y.V, out.tau, d_m + d_s)
        y_dot = materialize_cotangent(LoopState(eta_dot, V_dot, ctrl_dot), token)
        return y_dot, _step_record(t, y, eta_dot, ref, out, d_m, d_s)

    return f


def _plant_rhs(trajectory, plant, dist, boundaries):
    """Plant alone with tau held, for sampled mode: ``f((t, tau), (eta, V))``."""
    plant_forces = _plant_forces_fn(dist)

    def f(t, y, tau):
        ref, token = _reference_and_token(trajectory, t, boundaries)
        eta, V = materialize_cotangent(y, token)  # as in closed_loop_rhs
        heading = Heading.of(eta.z, token)
        eta_dot = heading.to_earth(V)
        d_m, d_s = plant_forces(t, eta, eta_dot, ref)
        V_dot = body_acceleration(plant, heading, V, tau, d_m + d_s)
        return (eta_dot, V_dot), (ref, eta_dot, d_m, d_s)

    return f


def grid_size(t_final: float, dt: float, mode: str = "continuous", ts: float | None = None):
    """(number of steps or periods, substeps per period) of DESIGN.md section 7."""
    if mode == "continuous":
        return int(round(t_final / dt)), 1
    substeps = int(round(ts / dt))
    return int(round(t_final / ts)), substeps


#: Most fine-grid steps one rollout may take: beyond this a dt is a typo, not a plan
#: (1e8 RK4 steps of C4 take about a minute on one CPU core even batched).
MAX_STEPS = 10**8


def _validate_static(dt, t_final, mode, ts, explicit_horizon: bool = True):
    """Check the grid of DESIGN.md section 7 before anything is built.

    An explicit ``t_final`` must be a whole number of steps (of ``ts`` in sampled mode):
    the run would otherwise end elsewhere than asked. A trajectory's own horizon is
    rounded to the grid as DESIGN.md section 7 says (SET2's T6 = 40 + 10 pi is no
    multiple of any dt).
    """
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    dt = real(dt, "dt", positive=True)
    t_final = real(t_final, "t_final", positive=True)
    if mode == "sampled":
        if ts is None:
            raise ValueError("sampled mode needs a positive sample time ts, got None")
        ts = real(ts, "ts (sample time)", positive=True)
        ratio = ts / dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"ts = {ts} must be a whole multiple of dt = {dt} (ts/dt = {ratio:.6g})"
            )
    elif ts is not None:
        raise ValueError("ts is only meaningful with mode='sampled'")
    if dt > t_final:
        raise ValueError(f"dt = {dt} is longer than the horizon t_final = {t_final}")
    period = ts if mode == "sampled" else dt
    n = t_final / period
    if n * (1 if mode == "continuous" else round(ts / dt)) > MAX_STEPS:
        raise ValueError(
            f"dt = {dt:g} over t_final = {t_final:g} s is {n * (period / dt):.3g} steps, more "
            f"than the {MAX_STEPS:.0e} one rollout may take; use a larger dt"
        )
    if explicit_horizon and abs(n - round(n)) > 1e-9 * max(1.0, n):
        name = "ts" if mode == "sampled" else "dt"
        raise ValueError(
            f"t_final = {t_final:g} s is not a whole number of steps of {name} = {period:g} s "
            f"(t_final/{name} = {n:.6g}); use t_final = {round(n) * period:.10g}"
        )


def split_per_axis_gains(gains):
    """Every per-axis ``(3,)`` gain as a :class:`Vec3` of its components, split once.

    The laws use a per-axis gain only componentwise, and a ``Vec3`` gain gives the same
    numbers. Split before the scan, not inside the step: under ``vmap`` a ``(3,)`` gain
    is a strided ``(batch, 3)`` array, and in reverse mode the cotangent of each
    in-step slice of it is a pad into that array, summed over every use (36 pads for
    C4's K per RK4 step) in one branchy scalar loop. Split, each component's cotangent
    is a contiguous ``(batch,)`` sum, padded back once after the scan.
    """
    return jax.tree_util.tree_map(lambda g: Vec3.of(g) if jnp.shape(g) == (3,) else g, gains)


def _finite_tree(tree):
    leaves = jax.tree_util.tree_leaves(tree)
    return functools.reduce(jnp.logical_and, [jnp.all(jnp.isfinite(x)) for x in leaves])


def make_rollout(
    controller: Controller | str,
    trajectory: Trajectory | str,
    *,
    dt: float = 1e-3,
    t_final: float | None = None,
    mode: str = "continuous",
    ts: float | None = None,
    history: bool = False,
    divergence_threshold: float = DIVERGENCE_THRESHOLD,
    abs_smoothing: tuple[float, float, float] | None = None,
    checkpoint: bool = False,
    fusion_boundaries: bool = True,
    allow_float32: bool = False,
):
    """Build ``rollout(gains, plant, model, disturbance, eta0, eta_dot0)``, pure and unjitted.

    The closed loop of DESIGN.md section 7 ((7), the controller's law, d_m (44)-(46) and
    d_s (47)) integrated by RK4 on ``t_k = k dt`` inside ``lax.scan``. Every argument of
    the returned function is an array pytree, so compose ``jax.jit``/``jax.vmap`` freely
    and a new gain value compiles nothing.

    Args:
        controller: a :class:`~usvjax.controllers.Controller` or its label ("C1"-"C4").
        trajectory: a :class:`~usvjax.trajectories.Trajectory` or its name ("SET1", "SET2").
        dt: RK4 step [s], > 0; continuous mode needs it inside RK4's stability region
            (:func:`check_step_size`).
        t_final: horizon [s]; None for the trajectory's own (rounded to the grid). An
            explicit value must be a whole number of steps of ``dt`` (of ``ts`` when
            sampled).
        mode: ``"continuous"`` (the controller inside the right-hand side) or
            ``"sampled"`` (the controller at ``t_k = k ts``, tau held in between).
        ts: the sample time [s] of sampled mode, a whole multiple of ``dt``; None in
            continuous mode.
        history: also return the full :data:`History` (``(N + 1, 3)`` arrays); else
            metrics only, with memory independent of the horizon.
        divergence_threshold: a tracking error beyond this (m or rad), or a non-finite
            state, marks the rollout diverged and freezes its state.
        abs_smoothing: per-axis eps (three numbers > 0) filling ``Metrics.smooth_miac``
            with the differentiable ``sqrt(e^2 + eps^2) - eps``; None for none.
        checkpoint: wrap each step in ``jax.checkpoint``, so reverse mode stores one carry
            (and the divergence guard's flag) per step, not every RK4 stage.
        fusion_boundaries: compute each stage of the right-hand side once per step
            (:mod:`usvjax._fusion`): 2-3x faster for a ``vmap``-ed batch on XLA:CPU, ~2x
            slower for a single rollout, same numbers; :func:`simulate` turns them off.
        allow_float32: run a controller whose float32 results are wrong
            (``Controller.float32_ok`` false) without ``jax_enable_x64`` anyway.

    Returns:
        ``rollout(gains, plant, model, dist, eta0, eta_dot0)`` giving
        :class:`~usvjax.metrics.Metrics`, or ``(Metrics, History)`` with ``history``. It
        carries ``n_steps``, ``substeps`` and ``t_final`` as attributes.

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
    _validate_static(dt, t_final, mode, ts, explicit)
    t_final = float(t_final)
    n_steps, substeps = grid_size(t_final, dt, mode, ts)
    n_fine = n_steps * substeps
    real(divergence_threshold, "divergence_threshold", positive=True)
    eps = None
    if abs_smoothing is not None:
        if not isinstance(abs_smoothing, (tuple, list)) or len(abs_smoothing) != 3:
            raise ValueError(f"abs_smoothing must be three positive numbers, got {abs_smoothing!r}")
        eps = tuple(real(x, "abs_smoothing", positive=True) for x in abs_smoothing)

    def rollout(gains, plant, model, dist, eta0, eta_dot0):
        gains = split_per_axis_gains(gains)
        eta0 = as_vec3(jnp.asarray(eta0, dtype=float))
        eta_dot0 = as_vec3(jnp.asarray(eta_dot0, dtype=float))
        dtype = eta0.x.dtype
        ref0 = trajectory(jnp.zeros((), dtype))
        y0 = initial_loop_state(controller, gains, model, ref0, eta0, eta_dot0)
        common = (controller, trajectory, gains, plant, model, dist, y0, dt)
        options = (dtype, history, divergence_threshold, eps, checkpoint, fusion_boundaries)
        if mode == "continuous":
            metrics, hist = _continuous(*common, n_steps, *options)
        else:
            metrics, hist = _sampled(*common, ts, n_steps, substeps, *options)
        metrics = finish_metrics(metrics, n_fine, eps)
        if history:
            # Vec3 fields of (N + 1,) arrays -> (N + 1, 3) arrays, once, at the end
            hist = jax.tree_util.tree_map(
                lambda v: to_array(v) if isinstance(v, Vec3) else v,
                hist,
                is_leaf=lambda v: isinstance(v, Vec3),
            )
            return metrics, hist
        return metrics

    rollout.n_steps = n_steps  # type: ignore[attr-defined]
    rollout.substeps = substeps  # type: ignore[attr-defined]
    rollout.t_final = t_final  # type: ignore[attr-defined]
    return rollout


_GUARD_FLAG = "usvjax_guard_flag"


def _checkpointed(step):
    """``jax.checkpoint(step)``, saving the guard's flag with the carry.

    The reverse pass needs the flag for every leaf's select, and recomputing it means
    recomputing the next state and testing every leaf for finiteness: measured on the
    C4 tuning loss (64 rollouts), one 450-operation loop and 57 of 636 kernels per
    reverse step, for one stored bool per rollout and step; value-and-grad 6-8 % faster
    (benchmarks/README.md).
    """
    policy = jax.checkpoint_policies.save_only_these_names(_GUARD_FLAG)
    return jax.checkpoint(step, policy=policy)


def _guard(y, y_next, e, t, t_next, diverged, t_div, threshold, token=None):
    """Freeze the state and record the time at the first non-finite state or |e| > threshold."""
    err_bad = functools.reduce(
        jnp.logical_or, [(jnp.abs(c) > threshold) | ~jnp.isfinite(c) for c in e]
    )
    # A boundary: every leaf's select (and in reverse mode its cotangent's) reads the
    # flag; fused, each of them would recompute the whole step to find it.
    err_bad, bad = materialize((err_bad, err_bad | ~_finite_tree(y_next)), token)
    bad = checkpoint_name(bad, _GUARD_FLAG)  # saved by _checkpointed
    first = bad & ~diverged
    t_div = jnp.where(first, jnp.where(err_bad, t, t_next), t_div)
    diverged = diverged | bad
    y_next = jax.tree_util.tree_map(lambda a, b: jnp.where(diverged, b, a), y_next, y)
    return y_next, diverged, t_div


def _continuous(
    controller,
    trajectory,
    gains,
    plant,
    model,
    dist,
    y0,
    dt,
    n_steps,
    dtype,
    history,
    threshold,
    eps=None,
    checkpoint=False,
    boundaries=True,
):
    f = closed_loop_rhs(controller, trajectory, gains, plant, model, dist, boundaries)
    _, out0 = f(jnp.zeros((), dtype), y0)
    acc0 = init_accumulator(out0, dtype)

    def step(carry, k):
        y, acc, diverged, t_div = carry
        t = k.astype(dtype) * dt
        y_next, out = rk4_step_with_breaks(f, t, y, dt, trajectory.breakpoints)
        acc = update_accumulator(acc, out.e, out.tau, eps)
        y_next, diverged, t_div = _guard(
            y, y_next, out.e, t, t + dt, diverged, t_div, threshold, t if boundaries else None
        )
        return (y_next, acc, diverged, t_div), (out if history else None)

    if checkpoint:
        step = _checkpointed(step)
    carry0 = (y0, acc0, jnp.zeros((), bool), jnp.full((), jnp.nan, dtype))
    (y_n, acc, diverged, t_div), outs = jax.lax.scan(step, carry0, jnp.arange(n_steps))
    _, out_n = f(jnp.asarray(n_steps, dtype) * dt, y_n)
    metrics = (acc, out0, out_n, diverged, t_div)
    hist = _append(outs, out_n) if history else None
    return metrics, hist


def _sampled(
    controller,
    trajectory,
    gains,
    plant,
    model,
    dist,
    y0,
    dt,
    ts,
    n_periods,
    substeps,
    dtype,
    history,
    threshold,
    eps=None,
    checkpoint=False,
    boundaries=True,
):
    plant_f = _plant_rhs(trajectory, plant, dist, boundaries)
    plant_forces = _plant_forces_fn(dist)

    def sample(t, y):
        ref, token = _reference_and_token(trajectory, t, boundaries)
        eta_dot = Heading.of(y.eta.z, token).to_earth(y.V)
        out, ctrl_dot = controller.law(gains, model, y.ctrl, ref, y.eta, eta_dot)
        return out, ctrl_dot, ref, eta_dot

    def record(t, y, out, ref, eta_dot):
        d_m, d_s = plant_forces(t, y.eta, eta_dot, ref)
        return _step_record(t, y, eta_dot, ref, out, d_m, d_s)

    zero_t = jnp.zeros((), dtype)
    out0_c, _, ref0, eta_dot0 = sample(zero_t, y0)
    out0 = record(zero_t, y0, out0_c, ref0, eta_dot0)
    acc0 = init_accumulator(out0, dtype)

    def period(carry, k):
        y, acc, diverged, t_div = carry
        t_k = k.astype(dtype) * ts
        out, ctrl_dot, ref, eta_dot = sample(t_k, y)

        def substep(inner, j):
            (eta, V), acc = inner
            t = t_k + j.astype(dtype) * dt
            (eta_n, V_n), (ref_j, _, _, _) = rk4_step_with_breaks(
                lambda tt, yy: plant_f(tt, yy, out.tau), t, (eta, V), dt, trajectory.breakpoints
            )
            acc = update_accumulator(acc, eta - ref_j.eta_d, out.tau, eps)
            return ((eta_n, V_n), acc), None

        ((eta_n, V_n), acc), _ = jax.lax.scan(substep, ((y.eta, y.V), acc), jnp.arange(substeps))
        ctrl_n = jax.tree_util.tree_map(lambda c, cd: c + ts * cd, y.ctrl, ctrl_dot)
        y_next = LoopState(eta_n, V_n, ctrl_n)
        e_k, token = y.eta - ref.eta_d, (t_k if boundaries else None)
        y_next, diverged, t_div = _guard(
            y, y_next, e_k, t_k, t_k + ts, diverged, t_div, threshold, token
        )
        rec = record(t_k, y, out, ref, eta_dot) if history else None
        return (y_next, acc, diverged, t_div), rec

    carry0 = (y0, acc0, jnp.zeros((), bool), jnp.full((), jnp.nan, dtype))
    if checkpoint:
        period = _checkpointed(period)
    (y_n, acc, diverged, t_div), outs = jax.lax.scan(period, carry0, jnp.arange(n_periods))
    t_n = jnp.asarray(n_periods, dtype) * ts
    out_nc, _, ref_n, eta_dot_n = sample(t_n, y_n)
    out_n = record(t_n, y_n, out_nc, ref_n, eta_dot_n)
    metrics = (acc, out0, out_n, diverged, t_div)
    hist = _append(outs, out_n) if history else None
    return metrics, hist


def _append(outs, last):
    return jax.tree_util.tree_map(
        lambda a, b: jnp.concatenate([a, jnp.asarray(b)[None]]), outs, last
    )


# ----------------------------------------------------------------------------- batching

#: Rollouts advanced together by :func:`batch_rollouts`. A block's working set (a few
#: hundred (block,) float64 arrays per step) then stays in a core's L2 cache. Measured
#: on the 2-core CI machine (C4, SET2, random plants and disturbances, 2 devices of
#: 2,048 rollouts each): blocks of 128 gave 2.57e6 rollout-steps/s, 256 2.66e6, 512
#: 2.00e6, one block of 2,048 (plain vmap) 2.19e6.
BLOCK_SIZE = 256


def batch_rollouts(fn, in_axes, block_size: int = BLOCK_SIZE):
    """``jax.vmap(fn, in_axes)`` evaluated block by block (``lax.map`` over blocks).

    Same results as the plain ``vmap`` (each rollout is independent); for a batch larger
    than ``block_size`` the batch is padded (with copies of its last member, dropped
    again) to whole blocks. ``in_axes`` entries must be 0 or None; outputs are batched
    on axis 0.
    """
    if not (isinstance(block_size, int) and block_size > 0):
        raise ValueError(f"block_size must be a positive integer, got {block_size!r}")
    if any(a not in (0, None) for a in in_axes):
        raise ValueError(f"batch_rollouts supports in_axes of 0 or None, got {in_axes!r}")
    vf = jax.vmap(fn, in_axes=in_axes)

    def run(*args):
        mapped = [a for a, ax in zip(args, in_axes, strict=True) if ax == 0]
        n = jax.tree_util.tree_leaves(mapped)[0].shape[0]
        if n <= block_size:
            return vf(*args)
        n_blocks = -(-n // block_size)
        pad = n_blocks * block_size - n

        def to_blocks(a):
            if pad:
                a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)])
            return a.reshape((n_blocks, block_size) + a.shape[1:])

        blocked = [
            jax.tree_util.tree_map(to_blocks, a) if ax == 0 else None
            for a, ax in zip(args, in_axes, strict=True)
        ]

        def one_block(xs):
            full = [x if ax == 0 else a for a, x, ax in zip(args, xs, in_axes, strict=True)]
            return vf(*full)

        out = jax.lax.map(one_block, blocked)
        return jax.tree_util.tree_map(
            lambda o: o.reshape((n_blocks * block_size,) + o.shape[2:])[:n], out
        )

    return run


# ----------------------------------------------------------------------------- step size


def _rk4_amplification(z: np.ndarray) -> np.ndarray:
    return np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)


def _max_stable_dt(eigs: np.ndarray) -> float:
    """Largest dt for which every decaying mode stays inside RK4's stability region."""
    eigs = eigs[eigs.real < -1e-12]
    if eigs.size == 0:
        return math.inf
    lo, hi = 0.0, 3.0 / np.max(np.abs(eigs))
    while np.all(_rk4_amplification(eigs * hi) <= 1.0):
        hi *= 2.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if np.all(_rk4_amplification(eigs * mid) <= 1.0):
            lo = mid
        else:
            hi = mid
    return lo


def closed_loop_eigenvalues(controller, trajectory, gains, model) -> np.ndarray:
    """Eigenvalues of the closed loop's Jacobian on the reference at t = 0.

    Linearised with the nominal model as plant and no disturbance, inside sat's boundary
    layer: this is where the sliding-mode loop is fastest, (Kv + xi/Delta) over the inertia.
    """
    controller = get_controller(controller)
    trajectory = get_trajectory(trajectory)
    jac = _closed_loop_jacobian(controller, trajectory)(gains, model)
    return np.linalg.eigvals(np.asarray(jac, dtype=float))


@functools.lru_cache(maxsize=32)
def _closed_loop_jacobian(controller: Controller, trajectory: Trajectory):
    @jax.jit
    def jacobian(gains, model):
        ref0 = trajectory(jnp.zeros(()))
        y0 = initial_loop_state(controller, gains, model, ref0, ref0.eta_d, ref0.eta_d_dot)
        f = closed_loop_rhs(controller, trajectory, gains, model, model, disturbance(False, False))
        flat, unravel = jax.flatten_util.ravel_pytree(y0)
        return jax.jacfwd(lambda z: jax.flatten_util.ravel_pytree(f(0.0, unravel(z))[0])[0])(flat)

    return jacobian


def check_step_size(
    controller, trajectory, gains, model, dt, mode="continuous", ts=None, warn_only=False
) -> float:
    """Refuse a dt outside RK4's stability region for the closed loop; return the bound.

    In continuous mode the whole loop is integrated by RK4, so ``dt`` must resolve the
    fastest closed-loop mode. In sampled mode RK4 integrates the plant alone (slow), and
    a sample time ``Ts`` with ``Ts |lambda_max| > 2`` gets a warning: the held control
    then over-corrects every sample and the loop chatters (as the paper's gains do at
    Ts = 0.01 s) or diverges.

    Args:
        controller: a Controller or its label.
        trajectory: a Trajectory or its name (the loop is linearised at its t = 0).
        gains: the controller's gains.
        model: the vessel both plant and model are taken to be.
        dt: the RK4 step [s].
        mode: ``"continuous"`` or ``"sampled"``.
        ts: the sample time of sampled mode.
        warn_only: warn instead of raising in continuous mode.

    Returns:
        The largest stable ``dt`` [s] (``inf`` if no mode decays).

    Raises:
        StepSizeError: continuous mode and ``dt`` above that bound.
    """
    eigs = closed_loop_eigenvalues(controller, trajectory, gains, model)
    fastest = float(np.max(np.abs(eigs)))
    bound = _max_stable_dt(eigs)
    if mode == "continuous" and dt > bound:
        msg = (
            f"dt = {dt:g} s is outside RK4's stability region for these gains: the fastest "
            f"closed-loop eigenvalue has |lambda| = {fastest:.4g} 1/s, so dt must be "
            f"<= {bound:.3g} s (use a smaller dt or mode='sampled')"
        )
        if warn_only:
            warnings.warn(msg, stacklevel=2)
        else:
            raise StepSizeError(msg)
    if mode == "sampled" and ts * fastest > 2.0:
        warnings.warn(
            f"ts = {ts:g} s with the fastest closed-loop mode |lambda| = {fastest:.4g} 1/s "
            f"(ts*|lambda| = {ts * fastest:.2f} > 2): expect chattering or divergence",
            stacklevel=2,
        )
    return bound


# ----------------------------------------------------------------------------- convenience


def initial_state(trajectory: Trajectory | str):
    """(eta0, eta_dot0) of the paper for a trajectory, as arrays."""
    trajectory = get_trajectory(trajectory)
    return jnp.asarray(trajectory.eta0, dtype=float), jnp.asarray(trajectory.eta_dot0, dtype=float)


@functools.lru_cache(maxsize=64)
def _compiled(controller, trajectory, dt, t_final, mode, ts, history, threshold, allow_float32):
    return jit(
        make_rollout(
            controller,
            trajectory,
            dt=dt,
            t_final=t_final,
            mode=mode,
            ts=ts,
            history=history,
            divergence_threshold=threshold,
            fusion_boundaries=False,  # one rollout: the boundaries would only cost
            allow_float32=allow_float32,
        )
    )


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
    gains=None,
    plant: VesselParams | None = None,
    model: VesselParams | None = None,
    dist: DisturbanceParams | None = None,
    eta0=None,
    eta_dot0=None,
    dt: float = 1e-3,
    t_final: float | None = None,
    mode: str = "continuous",
    ts: float | None = None,
    history: bool = True,
    check_dt: bool = True,
    allow_float32: bool = False,
) -> SimulationResult:
    """Validate the inputs, then run one jitted rollout.

    Args:
        controller: a :class:`~usvjax.controllers.Controller` or its label ("C1"-"C4").
        trajectory: a :class:`~usvjax.trajectories.Trajectory` or its name.
        gains: the controller's gain pytree; None for the paper's section V values.
        plant: the true vessel (:class:`~usvjax.vessel.VesselParams`); None for the
            ``cybership2`` preset.
        model: the controller's nominal model; None for the plant itself.
        dist: the disturbances (:func:`~usvjax.disturbances.disturbance`); None for
            both d_m (44)-(46) and d_s (47) on.
        eta0, eta_dot0: the initial pose and earth-frame velocity (3 components each);
            None for the paper's initial state of the trajectory.
        dt, t_final, mode, ts: the grid, as in :func:`make_rollout`.
        history: return the full :data:`History` beside the metrics.
        check_dt: refuse a ``dt`` outside RK4's stability region for these gains
            (:func:`check_step_size`).
        allow_float32: without ``jax_enable_x64``, run C3/C4 (``Controller.float32_ok``
            false) anyway.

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
    check_fields_finite(dist, "disturbance.")
    d_eta0, d_eta_dot0 = initial_state(trajectory)
    eta0 = _initial_vector(eta0, d_eta0, "eta0")
    eta_dot0 = _initial_vector(eta_dot0, d_eta_dot0, "eta_dot0")
    explicit = t_final is not None
    t_final = trajectory.t_final if t_final is None else t_final
    _validate_static(dt, t_final, mode, ts, explicit)
    t_final = float(t_final)
    if check_dt:
        check_step_size(controller, trajectory, gains, model, dt, mode, ts)
    fn = _compiled(
        controller,
        trajectory,
        float(dt),
        t_final if explicit else None,
        mode,
        None if ts is None else float(ts),
        history,
        DIVERGENCE_THRESHOLD,
        allow_float32,
    )
    out = fn(gains, plant, model, dist, eta0, eta_dot0)
    return SimulationResult(*out) if history else SimulationResult(out, None)
