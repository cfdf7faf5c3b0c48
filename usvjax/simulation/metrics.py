"""Tracking metrics: MIAC (48) per axis by the trapezoid rule, mean |tau|, max |e|.

MIAC_j = (1 / (N dt)) * trapezoid integral of |e_j| over the grid t_k = k dt, k = 0..N
(docs/design.md section 7). Inside a rollout the sums run in the scan carry, so a
metrics-only rollout needs O(1) memory whatever the horizon.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from usvjax.vec3 import Vec3, as_vec3, to_array

__all__ = ["Metrics", "miac", "trapezoid_mean", "AXES", "format_value", "status_line"]

AXES = ("x", "y", "psi")


class Metrics(NamedTuple):
    """Per-axis metrics of one rollout; NaN where ``diverged`` is True.

    Attributes:
        miac: (3,) MIAC (48) of x_e, y_e, psi_e.
        mean_abs_tau: (3,) trapezoid mean of |tau| (body frame: surge force, sway force,
            yaw moment).
        max_abs_e: (3,) max |e| over the grid.
        diverged: bool, the state became non-finite or |e| exceeded the threshold.
        t_diverged: time of that event, NaN if it did not happen.
        smooth_miac: (3,) MIAC with |e| replaced by ``sqrt(e^2 + eps^2) - eps`` when the
            rollout was built with ``abs_smoothing=eps`` (for gradients); else = miac.
        saturated_fraction: (3,) the fraction of the N RK4 steps whose command, at the
            step's start, the actuators cannot deliver (beyond ``max_tau``, or cut by
            the thrusters' limits; :meth:`~usvjax.simulation.closed_loop.ClosedLoop.saturated`);
            zero without actuator limits.
    """

    miac: jnp.ndarray
    mean_abs_tau: jnp.ndarray
    max_abs_e: jnp.ndarray
    diverged: jnp.ndarray
    t_diverged: jnp.ndarray
    smooth_miac: jnp.ndarray
    saturated_fraction: jnp.ndarray


class _Accumulator(NamedTuple):
    sum_abs_e: jnp.ndarray
    sum_abs_tau: jnp.ndarray
    max_abs_e: jnp.ndarray
    sum_smooth_e: jnp.ndarray
    sum_saturated: jnp.ndarray


def init_accumulator(out0, dtype):
    z = jnp.zeros((), dtype)
    z3 = Vec3(z, z, z)
    return _Accumulator(z3, z3, z3, z3, z3)


def smooth_abs(e, eps):
    """``sqrt(e^2 + eps^2) - eps``: differentiable at 0, never more than eps below |e|.

    ``e`` is a Vec3 or an array with the axis last; ``eps`` one value per axis.
    """
    if isinstance(e, Vec3):
        if eps is None:
            return abs(e)
        return e.map(lambda a, b: jnp.sqrt(a**2 + b**2) - b, tuple(eps))
    if eps is None:
        return jnp.abs(e)
    eps = jnp.asarray(eps, dtype=e.dtype)
    return jnp.sqrt(e**2 + eps**2) - eps


def update_accumulator(
    acc: _Accumulator, e: Vec3, tau: Vec3, eps=None, saturated=None
) -> _Accumulator:
    ae = abs(as_vec3(e))
    smooth = ae if eps is None else smooth_abs(as_vec3(e), eps)
    return _Accumulator(
        acc.sum_abs_e + ae,
        acc.sum_abs_tau + abs(as_vec3(tau)),
        acc.max_abs_e.map(jnp.maximum, ae),
        acc.sum_smooth_e + smooth,
        acc.sum_saturated if saturated is None else acc.sum_saturated + saturated,
    )


def finish_metrics(raw, n_intervals: int, eps=None) -> Metrics:
    """Close the running sums into trapezoid means.

    ``acc`` holds sums over grid points 0..N-1; the trapezoid over 0..N is
    ``sum_{0..N-1} + f_N/2 - f_0/2`` intervals-weighted, divided by N.
    """
    acc, out0, out_n, diverged, t_div = raw
    acc = _Accumulator(*(to_array(as_vec3(a)) for a in acc))
    e0, en = jnp.abs(to_array(as_vec3(out0.e))), jnp.abs(to_array(as_vec3(out_n.e)))
    tau0, taun = jnp.abs(to_array(as_vec3(out0.tau))), jnp.abs(to_array(as_vec3(out_n.tau)))
    miac_ = (acc.sum_abs_e + 0.5 * (en - e0)) / n_intervals
    tau_ = (acc.sum_abs_tau + 0.5 * (taun - tau0)) / n_intervals
    max_e = jnp.maximum(acc.max_abs_e, en)
    s0 = smooth_abs(to_array(as_vec3(out0.e)), eps)
    sn = smooth_abs(to_array(as_vec3(out_n.e)), eps)
    smooth_ = (acc.sum_smooth_e + 0.5 * (sn - s0)) / n_intervals
    saturated_ = acc.sum_saturated / n_intervals
    nan = jnp.full_like(miac_, jnp.nan)
    return Metrics(
        jnp.where(diverged, nan, miac_),
        jnp.where(diverged, nan, tau_),
        jnp.where(diverged, nan, max_e),
        diverged,
        t_div,
        jnp.where(diverged, nan, smooth_),
        jnp.where(diverged, nan, saturated_),
    )


def trapezoid_mean(values, dt: float) -> np.ndarray:
    """Trapezoid integral of ``values`` (N+1, ...) over a grid of spacing dt, over N dt."""
    values = np.asarray(values)
    n = values.shape[0] - 1
    integral = dt * (values.sum(axis=0) - 0.5 * (values[0] + values[-1]))
    return integral / (n * dt)


def miac(e_history: ArrayLike, dt: float) -> np.ndarray:
    """MIAC (48) per axis from an (N+1, 3) history of tracking errors on a uniform grid.

    Args:
        e_history: the tracking errors, (N + 1, 3), on the grid ``k dt``.
        dt: the grid step [s].
    """
    return trapezoid_mean(np.abs(np.asarray(e_history)), dt)


def format_value(v: float | None) -> str:
    """A metric for tables and progress lines: 4 significant digits, "n/a" for none.

    Args:
        v: the value (None or NaN: "n/a").
    """
    if v is None or (isinstance(v, float) and not np.isfinite(v)):
        return "n/a"
    return f"{v:.4g}" if abs(v) >= 1e-3 else f"{v:.3e}"


def status_line(diverged: bool, t_diverged: float | None, miac_values) -> str:
    """A run's result in one progress line: its MIAC per axis, or where it diverged.

    Args:
        diverged: whether it diverged.
        t_diverged: when [s].
        miac_values: MIAC (48) per axis.
    """
    if diverged:
        return f"DIVERGED at t = {float(t_diverged):.3f} s"
    values = (format_value(float(v)) for v in miac_values)
    return "MIAC " + " ".join(f"{a}={v}" for a, v in zip(AXES, values, strict=True))
