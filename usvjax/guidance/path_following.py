"""Path following: a guidance law (LOS, ILOS, ALOS) steering a speed and heading autopilot.

Trajectory tracking (the paper's C1-C4) asks the ship to be at ``eta_d(t)``; path
following asks it only to stay on the path, at a speed. Fossen 2021 (Handbook of
Marine Craft Hydrodynamics and Motion Control, 2nd ed., chapter 12): the guidance law
(:mod:`usvjax.guidance.laws`, a registry) turns the cross-track error of the active leg
into a desired course chi_d, a heading autopilot steers psi to it, a speed loop holds
the surge speed, and no sway force is applied (the vessel is underactuated in sway, as
path following assumes). The legs are the straight lines between the waypoints; the next leg becomes
active once the along-track distance passes the leg's length less the ``acceptance``
distance (Fossen's switching by passing the normal at the waypoint, for acceptance 0).

The autopilot, by pole placement on the nominal yaw and surge dynamics
``m33 r_dot + d33 r = tau_N``, ``m11 u_dot + d11 u = tau_X`` (M' (8), D' (10))::

    tau_N = -m33 wn^2 (ssa(psi - chi_d) + (wn / 10) z) - (2 zeta wn m33 - d33) r
    z_dot = ssa(psi - chi_d)
    tau_X = d11 U + m11 wu (U - u_r),        tau_Y = 0

``ssa`` maps an angle to [-pi, pi); the integral term (Fossen's PID pole placement,
``K_i = K_p wn / 10``) holds the heading against a steady yaw moment (the current's Munk
moment), without which ILOS's course could not be reached. With a current
(:mod:`usvjax.elements.current`) the ship crabs: its course differs from its heading by the
sideslip, and plain LOS settles off the path (``y_e = Delta tan(beta)``); ILOS's
integral state and ALOS's crab-angle estimate remove that offset. The plant is (7) in
the relative velocity, the paper's d_s (47) optional on top. A pure function of arrays:
``vmap`` over vessels or currents and ``grad`` apply.

It runs in the one closed loop of trajectory tracking
(:class:`~usvjax.simulation.closed_loop.ClosedLoop`, its modes and its guarded scan):
the autopilot is that loop's controller (:mod:`usvjax.guidance.autopilot`), the reference
is zero (the loop's error is the pose), the path and the guidance numbers are the
controller's values; what the loop does to a tracking law (every element, the noise, a
sampled controller with a delayed measurement) it does to the autopilot. The metrics are
the cross-track error of the active leg at every RK4 step, ``mean_abs_tau`` the
commanded force's (as tracking's ``Metrics``).
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.elements.current import current_velocity
from usvjax.elements.plant import disturbance
from usvjax.guidance.autopilot import AutopilotGains, path_autopilot
from usvjax.guidance.laws import GUIDANCE_LAWS, get_guidance_law
from usvjax.guidance.trajectories import Reference, Trajectory
from usvjax.simulation.blocks import HISTORY_BLOCK, carry_like, index_dtype, run_in_blocks
from usvjax.simulation.closed_loop import ClosedLoop, LoopState
from usvjax.simulation.modes import Continuous, Options
from usvjax.simulation.scan import run_block, run_periods, start_carry
from usvjax.validation import real
from usvjax.vec3 import Vec3
from usvjax.vessels.hull import VesselParams

__all__ = [
    "Path", "GuidanceSpec", "PathMetrics", "path_of", "follow_path",
    "GUIDANCE_NUMBERS", "LAW_GAINS",
]  # fmt: skip


class Path(NamedTuple):
    """Straight legs: start points ``(n, 2)`` [m], courses ``(n,)`` [rad], lengths [m]."""

    start: jnp.ndarray
    course: jnp.ndarray
    length: jnp.ndarray


class GuidanceSpec(NamedTuple):
    """Guidance and autopilot settings (module docstring).

    Attributes:
        kind: a registered guidance law (:mod:`usvjax.guidance.laws`): "los", "ilos",
            "alos".
        lookahead: Delta [m], > 0.
        kappa: ILOS integral gain, > 0 for "ilos" (read by ILOS only).
        gamma: ALOS adaptation gain [rad/(m s)], > 0 for "alos" (read by ALOS only;
            the default is critical damping for U = 1 m/s, Delta = 5 m).
        speed: the surge speed U [m/s], > 0.
        acceptance: distance before a leg's end where the next leg takes over [m], >= 0.
        wn, zeta: heading autopilot natural frequency [rad/s] and damping ratio, > 0.
        wu: surge speed loop bandwidth [1/s], > 0.
    """

    kind: str = "ilos"
    lookahead: float = 5.0
    kappa: float = 0.1
    gamma: float = 0.01
    speed: float = 1.0
    acceptance: float = 0.0
    wn: float = 2.0
    zeta: float = 1.0
    wu: float = 1.0

    def validate(self) -> GuidanceSpec:
        """This spec with ``kind`` as registered; refuses an unknown law or a bad number."""
        try:
            law = get_guidance_law(self.kind)
        except ValueError:
            raise ValueError(f"guidance kind must be one of {tuple(GUIDANCE_LAWS)}, "
                             f"got {self.kind!r}") from None  # fmt: skip
        for name in ("lookahead", "speed", "wn", "zeta", "wu", *law.gains):
            real(getattr(self, name), f"guidance {name}", positive=True)
        for name in ("acceptance", *LAW_GAINS):
            real(getattr(self, name), f"guidance {name}", nonnegative=True)
        return self._replace(kind=law.name)

    @property
    def law(self):
        """The :class:`~usvjax.guidance.laws.GuidanceLaw` of ``kind``."""
        return get_guidance_law(self.kind)

    def numbers(self) -> dict:
        """``{field: float array}`` of :data:`GUIDANCE_NUMBERS`: the run's traced values
        (``kind`` is its structure)."""
        return {f: jnp.asarray(getattr(self, f), dtype=float) for f in GUIDANCE_NUMBERS}


class PathMetrics(NamedTuple):
    """Cross-track statistics of one run [m], mean |tau| per axis, divergence."""

    mean_abs_cross_track: jnp.ndarray
    max_abs_cross_track: jnp.ndarray
    final_abs_cross_track: jnp.ndarray  # mean over the last 10 % of the grid
    mean_abs_tau: jnp.ndarray
    diverged: jnp.ndarray
    t_diverged: jnp.ndarray


def path_of(points, closed: bool = False) -> Path:
    """The straight legs through ``points`` (``(n, 2)``, n >= 2), closed back to the first.

    Args:
        points: the waypoints [m].
        closed: add the leg from the last waypoint to the first.
    """
    pts = np.asarray(points, dtype=float)
    nodes = np.vstack([pts, pts[:1]]) if closed else pts
    legs = np.diff(nodes, axis=0)
    return Path(
        jnp.asarray(nodes[:-1]), jnp.asarray(np.arctan2(legs[:, 1], legs[:, 0])),
        jnp.asarray(np.hypot(legs[:, 0], legs[:, 1])),
    )  # fmt: skip


_ZERO3 = Vec3(0.0, 0.0, 0.0)
#: The reference of path following: zero, so that the loop's ``e`` is the pose and its
#: ``e_dot`` the ground velocity.
_AT_REST = Reference(_ZERO3, _ZERO3, _ZERO3, 0.0)


#: The numeric fields of :class:`GuidanceSpec`: traced values of the compiled run.
GUIDANCE_NUMBERS = ("lookahead", "kappa", "gamma", "speed", "acceptance", "wn", "zeta", "wu")
#: The fields only some laws read (:attr:`~usvjax.guidance.laws.GuidanceLaw.gains`).
LAW_GAINS = ("kappa", "gamma")


def follow_path(
    plant: VesselParams,
    path: Path,
    guidance: GuidanceSpec,
    *,
    dt: float,
    n_steps: int,
    current=(0.0, 0.0),
    ds_scale=0.0,
    eta0=None,
    history: bool = False,
    threshold: float = 1e3,
    model: VesselParams | None = None,
    tuned: dict | None = None,
    dist=None,
    mode=None,
):
    """One path-following run of ``n_steps`` RK4 steps of ``dt``.

    Args:
        plant: the vessel (7); the autopilot uses its M' and D' too unless ``model``.
        path: the legs (:func:`path_of`).
        guidance: a validated :class:`GuidanceSpec`: its ``kind`` is structure, its
            numbers are traced values (another lookahead compiles nothing).
        dt, n_steps: the grid (static).
        current: ``(V_c [m/s], beta_c [rad])`` (:mod:`usvjax.elements.current`).
        ds_scale: scale of the paper's d_s (47), per axis or one number (0: off).
        eta0: the initial pose; None for the first waypoint, heading along its leg (at
            speed U relative to the water).
        history: also return ``(t, eta, cross, tau)`` (``tau`` the delivered force) at
            every RK4 step (continuous) or sample (sampled), and at the end.
        threshold: |y_e| beyond which the run counts as diverged [m].
        model: the vessel the autopilot's pole placement assumes (None: ``plant``), as
            in a sweep where the true plant varies around it.
        tuned: None, or ``{field: value}`` of numeric :class:`GuidanceSpec` fields that
            replace the spec's: what a gradient tunes (:mod:`tuning.path_tune`).
        dist: None, or a :class:`~usvjax.elements.plant.DisturbanceParams` whose
            elements act on the plant as in trajectory tracking: the sea, its drift, the
            wind, registered force elements, the current's Gauss-Markov part (about
            ``current``), the thrusters' allocation, limits and lag, and the sensors'
            noise on what the autopilot measures (one draw per step, or per sample).
            Its ``dm_scale``, ``ds_scale`` and ``current`` are not read (``ds_scale``,
            ``current`` above).
        mode: None (continuous: the autopilot at every RK4 stage), or a
            :class:`~usvjax.simulation.modes.Sampled` (the autopilot at ``t_k = k ts``
            with its command held, its integral states stepped by Euler at ts, and the
            measurement ``delay`` samples old); ``n_steps`` a whole number of samples.

    Returns:
        :class:`PathMetrics`, or ``(PathMetrics, history)``.
    """
    numbers = guidance.numbers()
    numbers.update(tuned or {})
    values = {"current": current, "ds_scale": ds_scale, "eta0": eta0, "threshold": threshold,
              "model": model, "dist": dist}  # fmt: skip
    if not history:
        return _follow(plant, path, guidance.kind, numbers, dt=dt, n_steps=n_steps, mode=mode,
                       **values)  # fmt: skip
    return _follow_in_blocks(plant, path, guidance.kind, numbers, dt, n_steps, mode, values)


def _grid(mode, n_steps: int, dt: float):
    """The mode (None: continuous), the periods of ``n_steps`` RK4 steps and the tail's
    steps (the last 10 %, the final cross-track error's)."""
    mode = Continuous() if mode is None else mode
    n_periods, substeps = mode.periods(n_steps * dt, dt)
    if n_periods * substeps != n_steps:
        raise ValueError(f"{n_steps} steps of dt = {dt} s are not a whole number of samples "
                         f"of ts = {mode.ts} s")  # fmt: skip
    return mode, n_periods, max(1, math.ceil(0.1 * n_steps))


def _path_loop(plant, path, kind, numbers, n_steps, tail, current, ds_scale, eta0, model,
               dist, *, dt, horizon):  # fmt: skip
    """The one closed loop (usvjax.simulation) of a path-following run and its state at
    t = 0: the autopilot as its controller, a zero reference (so that e is the pose), the
    elements of dist on the plant. ``n_steps`` and ``tail`` may be values."""
    controller = path_autopilot(kind)
    model = plant if model is None else model
    dtype = jnp.asarray(path.start).dtype
    gains = AutopilotGains(path, numbers, jnp.asarray((n_steps - tail - 0.5) * dt, dtype))
    dist = _path_disturbance(dist, current, ds_scale, dtype)
    if eta0 is None:
        eta0 = jnp.stack([path.start[0, 0], path.start[0, 1], path.course[0]])
    eta0 = Vec3.of(jnp.asarray(eta0, dtype=dtype))
    zero = jnp.zeros((), dtype=dtype)
    at_rest = Trajectory("path", lambda t: _AT_REST, horizon, (0.0,) * 3, (0.0,) * 3)
    loop = ClosedLoop.build(controller, at_rest, gains, plant, model, dist, False)
    ctrl0 = controller.init(gains, model, _AT_REST, eta0, None)
    y0 = LoopState(eta0, Vec3(zero + numbers["speed"], zero, zero), ctrl0)  # U through the water
    return loop, loop.with_actuator_state(y0), dtype


def _path_metrics(raw, n_steps, tail) -> PathMetrics:
    acc, _, _, diverged, t_div = raw
    nan = jnp.where(diverged, jnp.nan, 1.0)
    return PathMetrics(
        acc.sum_abs_e.x / n_steps * nan, acc.max_abs_e.x * nan, acc.sum_abs_e.y / tail * nan,
        jnp.stack(list(acc.sum_abs_tau)) / n_steps * nan, diverged, t_div,
    )  # fmt: skip


@functools.partial(jax.jit, static_argnames=("kind", "dt", "n_steps", "mode"))
def _follow(plant, path, kind, numbers, *, dt, n_steps, current, ds_scale, eta0, threshold,
            model, dist, mode):  # fmt: skip
    mode, n_periods, tail = _grid(mode, n_steps, dt)
    loop, y0, dtype = _path_loop(plant, path, kind, numbers, n_steps, tail, current, ds_scale,
                                 eta0, model, dist, dt=dt, horizon=n_steps * dt)  # fmt: skip
    raw, _ = run_periods(mode, loop, y0, dt, n_periods, Options(dtype, False, threshold))
    return _path_metrics(raw, n_steps, tail)


def _path_carry(plant, path, numbers, n_steps, tail, current, ds_scale, eta0, model, dist, *,
                kind, dt, mode):  # fmt: skip
    loop, y0, dtype = _path_loop(plant, path, kind, numbers, n_steps, tail, current, ds_scale,
                                 eta0, model, dist, dt=dt, horizon=HISTORY_BLOCK * dt)  # fmt: skip
    return start_carry(mode, loop, y0, Options(dtype, True, 1.0))


@functools.partial(jax.jit, static_argnames=("kind", "dt", "mode"))
def _follow_block(plant, path, kind, numbers, n_steps, tail, current, ds_scale, eta0, model,
                  dist, threshold, carry, k0, m, *, dt, mode):  # fmt: skip
    # a history run's block (usvjax.simulation.blocks): the horizon a value
    loop, y0, dtype = _path_loop(plant, path, kind, numbers, n_steps, tail, current, ds_scale,
                                 eta0, model, dist, dt=dt, horizon=HISTORY_BLOCK * dt)  # fmt: skip
    opts = Options(dtype, True, threshold)
    carry, raw, rows, last = run_block(mode, loop, y0, dt, carry, k0, m, HISTORY_BLOCK, opts)
    return carry, _path_metrics(raw, n_steps, tail), raw[1], rows, last


def _follow_in_blocks(plant, path, kind, numbers, dt, n_steps, mode, values):
    """:func:`follow_path` with its history, in blocks: every horizon one program."""
    mode, n_periods, tail = _grid(mode, n_steps, dt)
    counts = (np.asarray(n_steps, index_dtype()), np.asarray(tail, index_dtype()))
    rest = (*counts, *(values[k] for k in ("current", "ds_scale", "eta0", "model", "dist")))
    start = functools.partial(_path_carry, kind=kind, dt=dt, mode=mode)
    carry = carry_like(("path", kind, dt, mode), start, plant, path, numbers, *rest)
    args = (plant, path, kind, numbers, *rest, values["threshold"])
    metrics, hist = run_in_blocks(_follow_block, args, carry, n_periods, HISTORY_BLOCK, dt=dt,
                                  mode=mode)  # fmt: skip
    steps = (hist.t, hist.eta, hist.e[:, 0], hist.tau_delivered)
    return metrics, tuple(jax.device_put(a) for a in steps)


def _path_disturbance(dist, current, ds_scale, dtype):
    """``dist`` (or none) as path following reads it: no d_m (its terms are of a tracking
    error), d_s (47) at ``ds_scale`` with zero phases, the mean current ``current``."""
    base = disturbance(dm=False, ds=False) if dist is None else dist
    return base._replace(
        dm_scale=None,
        ds_scale=jnp.broadcast_to(jnp.asarray(ds_scale, dtype=dtype), (3,)),
        ds_phase=jnp.zeros((3, 2), dtype), current=current_velocity(*current),
    )  # fmt: skip
