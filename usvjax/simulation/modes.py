"""How the controller meets the plant in time: :class:`Continuous` and :class:`Sampled`.

docs/design.md section 7:

- :class:`Continuous` (default): the controller is evaluated inside the right-hand side;
  plant and controller states advance together by RK4 on ``t_k = k dt``, ``k = 0..N``,
  ``N = round(t_final / dt)``.
- :class:`Sampled`: at ``t_k = k Ts`` the controller reads (eta, eta_dot) and computes
  ``tau_k`` and its state derivative; ``tau_k`` is held for ``Ts`` while the plant takes
  ``Ts / dt`` RK4 substeps of ``dt``; then the controller state takes one forward-Euler
  step of ``Ts``. Metrics are taken on the fine grid ``j dt``; the history at samples.

A mode is a small frozen object with one method, :meth:`period`, that advances the loop
by one of its periods and accumulates the metrics;
:func:`~usvjax.simulation.scan.run_periods` is the one scan both share, with the
divergence guard and the optional checkpointing. Why objects and
not a string switch: a new mode (a delayed or multirate controller) is one class, and
its grid checks live with it.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from typing import Any, ClassVar, NamedTuple

import jax
import jax.flatten_util
import jax.numpy as jnp

from usvjax.simulation.closed_loop import ClosedLoop, LoopState, StepOutput
from usvjax.simulation.integrator import rk4_step_with_breaks
from usvjax.simulation.metrics import update_accumulator
from usvjax.validation import real

__all__ = ["Continuous", "Sampled", "Mode", "MODES", "MAX_STEPS", "as_mode", "mode_record",
           "record_with_mode",
           "check_grid"]  # fmt: skip

MODES = ("continuous", "sampled")

#: Most fine-grid steps one rollout may take: beyond this a dt is a typo, not a plan.
MAX_STEPS = 10**8


class Options(NamedTuple):
    """What every mode's scan needs besides the loop (static, but for ``eps``, which may
    be traced values)."""

    dtype: Any
    history: bool
    threshold: float
    eps: tuple | None = None
    checkpoint: bool = False
    chunk: int | None = None  # a traced horizon: periods per inner scan (run_periods)


def _scored_only(rhs):
    """``rhs`` whose record keeps only what the metrics and the guard read (``e``,
    ``tau``): the step's loops carry the record (:mod:`usvjax.simulation.integrator`)."""

    def f(t, y):
        y_dot, out = rhs(t, y)
        return y_dot, StepOutput(None, None, None, None, out.e, out.tau, None, None, None)

    return f


@dataclass(frozen=True)
class Continuous:
    """The controller inside the right-hand side; one RK4 step of ``dt`` per period."""

    name: ClassVar[str] = "continuous"

    def periods(self, t_final: float, dt: float) -> tuple[int, int]:
        """(number of periods, fine steps per period)."""
        return int(round(t_final / dt)), 1

    def period_length(self, dt: float) -> float:
        return dt

    def prepare(self, loop: ClosedLoop, y0: LoopState) -> LoopState:
        """``y0`` as the scan carries it (unchanged)."""
        return y0

    def start(self, loop: ClosedLoop, y0: LoopState, dtype):
        """The record at t = 0."""
        return loop.once("rhs")(jnp.zeros((), dtype), y0)[1]

    def period(self, loop: ClosedLoop, y, acc, k, dt, opts: Options):
        t = k.astype(opts.dtype) * dt
        rhs = loop.once("rhs") if opts.history else _scored_only(loop.once("rhs"))
        y_next, out = rk4_step_with_breaks(
            rhs, t, y, dt, loop.trajectory.breakpoints, loop.loops_stages
        )
        acc = update_accumulator(acc, out.e, out.tau, opts.eps, loop.saturated(out.tau, y.V))
        y_next = y_next._replace(ctrl=loop.after_period(y_next.ctrl, y_next.e))
        return y_next, acc, out.e, t, t + dt, out

    def finish(self, loop: ClosedLoop, y_n: LoopState, t_n):
        """The record at the final time."""
        return loop.once("rhs")(t_n, y_n)[1]


@dataclass(frozen=True)
class Sampled:
    """The controller at ``t_k = k ts``, tau held in between (zero-order hold).

    With ``delay = d`` the controller at t_k sees the pose and velocity measured at
    ``t_{k-d}`` (before t = 0: the initial state), expressed against the reference at
    t_k: ``e_seen = e(t_{k-d}) + eta_d(t_{k-d}) - eta_d(t_k)``, likewise e_dot. The loop
    carries the d last measurements as one ring of d slots (:attr:`LoopState.meas`); d
    is bounded by the run's number of samples (:func:`check_grid`).

    Args:
        ts: the sample time [s], a whole multiple of the RK4 step.
        delay: the measurement delay in samples, >= 0.
    """

    ts: float
    delay: int = 0
    name: ClassVar[str] = "sampled"

    def __post_init__(self):
        if isinstance(self.delay, bool) or not isinstance(self.delay, int) or self.delay < 0:
            raise ValueError(f"delay must be a whole number of samples >= 0, got {self.delay!r}")

    def prepare(self, loop: ClosedLoop, y0: LoopState) -> LoopState:
        """``y0`` with the delay's buffer filled with the measurement at t = 0."""
        if not self.delay:
            return y0
        zero = jnp.zeros_like(y0.e.x)
        fill = lambda x: jnp.broadcast_to(x, (self.delay, *jnp.shape(x)))  # noqa: E731
        return y0._replace(meas=jax.tree_util.tree_map(fill, loop.measurement(zero, y0)))

    def _slot(self, k):
        """The buffer's slot of sample k: it holds the measurement of sample k - d (a
        ring of d slots, read and then overwritten at each sample: one array, whatever
        d, instead of d carried leaves)."""
        return jnp.asarray(k) % self.delay

    def _seen(self, loop: ClosedLoop, t_k, y: LoopState, k):
        """The delayed ``(e, e_dot)`` the controller sees at t_k (sample ``k``), or None
        without delay."""
        if not self.delay:
            return None
        slot = self._slot(k)
        e_old, e_dot_old = jax.tree_util.tree_map(lambda b: b[slot], y.meas)
        then = loop.trajectory(jnp.maximum(t_k - self.delay * self.ts, 0.0))
        now = loop.trajectory(t_k)
        return (e_old + (then.eta_d - now.eta_d),
                e_dot_old + (then.eta_d_dot - now.eta_d_dot))  # fmt: skip

    def periods(self, t_final: float, dt: float) -> tuple[int, int]:
        return int(round(t_final / self.ts)), int(round(self.ts / dt))

    def period_length(self, dt: float) -> float:
        return self.ts

    def start(self, loop: ClosedLoop, y0: LoopState, dtype):
        zero = jnp.zeros((), dtype)
        out, _, ref, eta_dot = loop.once("sample")(zero, y0, self._seen(loop, zero, y0, 0))
        return loop.once("sample_record")(zero, y0, out, ref, eta_dot)

    def period(self, loop: ClosedLoop, y, acc, k, dt, opts: Options):
        ts = self.ts
        substeps = int(round(ts / dt))
        t_k = k.astype(opts.dtype) * ts
        out, ctrl_dot, ref, eta_dot = loop.once("sample")(t_k, y, self._seen(loop, t_k, y, k))
        # the measurement now takes the slot of the oldest, just read
        meas_n = ()
        if self.delay:
            slot = self._slot(k)
            now = (y.e, eta_dot - ref.eta_d_dot)
            if loop.controller.velocity != "ground":
                now = loop.measurement(t_k, y)
            meas_n = jax.tree_util.tree_map(lambda b, x: b.at[slot].set(x), y.meas, now)
        saturated = loop.saturated(out.tau, y.V)  # the command is held over the period
        plant_rhs = loop.once("plant_rhs")

        def substep(inner, j):
            plant, acc = inner
            t = t_k + j.astype(opts.dtype) * dt
            plant_n, _ = rk4_step_with_breaks(
                lambda tt, yy: plant_rhs(tt, yy, out.tau), t, plant, dt,
                loop.trajectory.breakpoints, loop.loops_stages,
            )  # fmt: skip
            acc = update_accumulator(acc, loop.scored(t, y.ctrl, plant[0]), out.tau, opts.eps,
                                     saturated)  # fmt: skip
            return (plant_n, acc), None

        plant0 = (y.e, y.V, y.act)  # the thrusters' tau_a, if any, evolve with the plant
        ((e_n, V_n, act_n), acc), _ = jax.lax.scan(substep, (plant0, acc), jnp.arange(substeps))
        ctrl_n = jax.tree_util.tree_map(lambda c, cd: c + ts * cd, y.ctrl, ctrl_dot)
        ctrl_n = loop.after_period(ctrl_n, e_n)
        rec = loop.once("sample_record")(t_k, y, out, ref, eta_dot) if opts.history else None
        scored = loop.scored(t_k, y.ctrl, y.e)
        return LoopState(e_n, V_n, ctrl_n, act_n, meas_n), acc, scored, t_k, t_k + ts, rec

    def finish(self, loop: ClosedLoop, y_n: LoopState, t_n):
        k_n = jnp.round(t_n / self.ts).astype(jnp.int32) if self.delay else 0
        out, _, ref, eta_dot = loop.once("sample")(t_n, y_n, self._seen(loop, t_n, y_n, k_n))
        return loop.once("sample_record")(t_n, y_n, out, ref, eta_dot)


#: What a configuration's ``mode`` holds.
Mode = Continuous | Sampled


def as_mode(mode: str | Mode, ts: float | None = None) -> Mode:
    """A mode object from ``"continuous"``, ``"sampled"`` (with ``ts``) or a mode object.

    The strings are the Python API's shorthand (``simulate(..., mode="sampled", ts=0.01)``);
    a configuration holds the object.
    """
    if isinstance(mode, (Continuous, Sampled)):
        if ts is not None:
            raise ValueError("give the sample time in the mode object, Sampled(ts), not as ts")
        return mode
    if mode not in MODES:
        raise ValueError(f"mode must be one of {MODES}, got {mode!r}")
    if mode == "continuous":
        if ts is not None:
            raise ValueError("ts is only meaningful with mode='sampled'")
        return Continuous()
    if ts is None:
        raise ValueError("sampled mode needs a positive sample time ts (Sampled(ts)), got None")
    return Sampled(real(ts, "ts (sample time)", positive=True))


def mode_record(mode: Mode) -> dict:
    """The keys a run's record gives a mode: ``{"mode": name, "ts": Ts or None}``, and
    ``"delay"`` when there is one (what a resumed run's record is compared on).

    Args:
        mode: a mode object.
    """
    record = {"mode": mode.name, "ts": getattr(mode, "ts", None)}
    return record | ({"delay": mode.delay} if getattr(mode, "delay", 0) else {})


def record_with_mode(config, **replaced) -> dict:
    """A configuration dataclass as its record: its fields (``replaced`` ones changed,
    as ``dataclasses.replace``), the mode as :func:`mode_record`'s keys.

    Args:
        config: a dataclass with a ``mode`` field holding a mode object.
        **replaced: fields to record otherwise (e.g. ``file=None``).
    """
    d = asdict(replace(config, mode=Continuous(), **replaced))
    del d["mode"]
    return d | mode_record(config.mode)


def check_grid(
    dt: float,
    t_final: float,
    mode: str | Continuous | Sampled = "continuous",
    ts: float | None = None,
    explicit_horizon: bool = True,
) -> Continuous | Sampled:
    """Check the grid of docs/design.md section 7 before anything is built; return the mode.

    An explicit ``t_final`` must be a whole number of periods (``dt``, or ``ts`` when
    sampled): the run would otherwise end elsewhere than asked. A trajectory's own
    horizon is rounded to the grid as docs/design.md section 7 says (SET2's T6 = 40 + 10 pi
    is no multiple of any dt).

    Args:
        dt: the RK4 step [s], > 0.
        t_final: the horizon [s], > 0.
        mode: ``"continuous"``, ``"sampled"`` or a mode object.
        ts: the sample time of ``"sampled"``.
        explicit_horizon: ``t_final`` was given by the user (not the trajectory's own).

    Raises:
        ValueError: the first inconsistency, named in one line.
    """
    mode = as_mode(mode, ts)
    dt = real(dt, "dt", positive=True)
    t_final = real(t_final, "t_final", positive=True)
    if isinstance(mode, Sampled):
        ratio = mode.ts / dt
        if abs(ratio - round(ratio)) > 1e-9 * max(1.0, ratio) or round(ratio) < 1:
            raise ValueError(
                f"ts = {mode.ts} must be a whole multiple of dt = {dt} (ts/dt = {ratio:.6g})"
            )
    if dt > t_final:
        raise ValueError(f"dt = {dt} is longer than the horizon t_final = {t_final}")
    period = mode.period_length(dt)
    if period > t_final:
        # round(t_final / ts) would be 0 or 1 sample: no run or one past the horizon
        raise ValueError(f"ts = {period} is longer than the horizon t_final = {t_final}")
    n = t_final / period
    if isinstance(mode, Sampled) and mode.delay >= round(n):
        raise ValueError(
            f"a measurement delay of {mode.delay} samples ({mode.delay * period:g} s) is not "
            f"shorter than the run's {round(n)} samples (t_final = {t_final:g} s)"
        )
    if n * round(period / dt) > MAX_STEPS:
        raise ValueError(
            f"dt = {dt:g} over t_final = {t_final:g} s is {n * (period / dt):.3g} steps, more "
            f"than the {MAX_STEPS:.0e} one rollout may take; use a larger dt"
        )
    if explicit_horizon and abs(n - round(n)) > 1e-9 * max(1.0, n):
        name = "ts" if isinstance(mode, Sampled) else "dt"
        raise ValueError(
            f"t_final = {t_final:g} s is not a whole number of steps of {name} = {period:g} s "
            f"(t_final/{name} = {n:.6g}); use t_final = {round(n) * period:.10g}"
        )
    return mode
