"""Whether RK4 with a given dt is stable for a closed loop: :func:`check_step_size`.

The sliding-mode loops are stiff inside sat's boundary layer, (Kv + xi/Delta) over the
inertia, and an RK4 step outside the stability region there silently gives garbage (or
a divergence far from its cause). The check linearises the loop at t = 0 and compares
dt with RK4's stability region along the eigenvalues, before anything is compiled.
"""

from __future__ import annotations

import functools
import math
import warnings
from dataclasses import replace
from typing import Any

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np

from usvjax.backend.compile import call_in_turn
from usvjax.backend.memo import memoized
from usvjax.controllers import Controller, get_controller
from usvjax.elements.plant import disturbance
from usvjax.guidance.trajectories import Trajectory, get_trajectory
from usvjax.simulation.closed_loop import closed_loop_rhs, initial_loop_state
from usvjax.simulation.modes import Continuous, Sampled, as_mode
from usvjax.validation import strongly_typed
from usvjax.vessels.hull import VesselParams

__all__ = ["StepSizeError", "check_step_size", "closed_loop_eigenvalues"]


class StepSizeError(ValueError):
    """dt is outside RK4's stability region for the closed loop's fastest mode."""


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


def closed_loop_eigenvalues(
    controller: Controller | str, trajectory: Trajectory | str, gains: Any, model: VesselParams
) -> np.ndarray:
    """Eigenvalues of the closed loop's Jacobian on the reference at t = 0.

    Linearised with the nominal model as plant and no disturbance, inside sat's boundary
    layer: this is where the sliding-mode loop is fastest, (Kv + xi/Delta) over the inertia.

    Args:
        controller: a Controller or its name.
        trajectory: a Trajectory or its name.
        gains: the controller's gains.
        model: the vessel taken as both plant and model.
    """
    controller = get_controller(controller)
    trajectory = get_trajectory(trajectory)
    gains, model = strongly_typed((gains, model))  # one program for 25.0 and float64(25)
    # the reference at t = 0 reads neither the horizon nor the name
    shape = replace(trajectory.structure(), name="", t_final=1.0)

    def reference():
        return _reference_at_zero(shape)(trajectory.values())

    def at(ref0):
        jac = call_in_turn(_closed_loop_jacobian(controller), gains, model, ref0)
        return np.linalg.eigvals(np.asarray(jac, dtype=float))

    ref = _own_reference(shape)
    code = [_code_name(controller.law), _code_name(controller.init)]
    if ref is None or not all(c.startswith("usvjax.") for c in code):
        return at(reference())
    # usvjax's own code only, since the key holds its sources (usvjax.backend.memo)
    law = f"{controller.name} ({', '.join(code)}, velocity {controller.velocity})"

    def on_the_reference():
        # The Jacobian reads the trajectory only at t = 0: a path edited past its
        # start (a later waypoint moved) finds the result kept for its reference there.
        ref0 = reference()
        return memoized(f"closed-loop eigenvalues: {law} at a reference", (gains, model, ref0),
                        lambda: at(ref0))  # fmt: skip

    kind = f"closed-loop eigenvalues: {law} on {ref} {shape.breakpoints}"
    return memoized(kind, (gains, model, trajectory.values()), on_the_reference)


def _code_name(code) -> str:
    """``module.qualname`` of a function or class (stable across processes)."""
    return f"{getattr(code, '__module__', '')}.{getattr(code, '__qualname__', '')}"


def _own_reference(shape: Trajectory) -> str | None:
    """A stable name of the reference's code when it is usvjax's own, else None."""
    ref = shape.reference
    name = _code_name(type(ref.structure) if hasattr(ref, "structure") else ref)
    if not name.startswith("usvjax."):
        return None
    return f"{name} {ref.structure!r}" if hasattr(ref, "structure") else name


@functools.lru_cache(maxsize=64)
def _reference_at_zero(structure: Trajectory):
    # one small program per trajectory structure (a waypoint path's numbers are its
    # argument) instead of an eager operation per primitive
    return jax.jit(lambda values: structure.bind(values)(jnp.zeros(())))


@functools.lru_cache(maxsize=32)
def _closed_loop_jacobian(controller: Controller):
    # One program per controller: the trajectory enters only through its reference at
    # t = 0, a value, so every trajectory (and every waypoint mission) shares it.
    @jax.jit
    def jacobian(gains, model, ref0):
        frozen = Trajectory("reference at t = 0", lambda t: ref0, 1.0, (0.0,) * 3, (0.0,) * 3)
        y0 = initial_loop_state(controller, gains, model, ref0, ref0.eta_d, ref0.eta_d_dot)
        f = closed_loop_rhs(controller, frozen, gains, model, model, disturbance(False, False))
        flat, unravel = jax.flatten_util.ravel_pytree(y0)
        return jax.jacfwd(lambda z: jax.flatten_util.ravel_pytree(f(0.0, unravel(z))[0])[0])(flat)

    return jacobian


def check_step_size(
    controller: Controller | str,
    trajectory: Trajectory | str,
    gains: Any,
    model: VesselParams,
    dt: float,
    mode: str | Continuous | Sampled = "continuous",
    ts: float | None = None,
    warn_only: bool = False,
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
        mode: ``"continuous"``, ``"sampled"`` or a mode object.
        ts: the sample time of sampled mode.
        warn_only: warn instead of raising in continuous mode.

    Returns:
        The largest stable ``dt`` [s] (``inf`` if no mode decays).

    Raises:
        StepSizeError: continuous mode and ``dt`` above that bound.
    """
    mode = as_mode(mode, ts)
    eigs = closed_loop_eigenvalues(controller, trajectory, gains, model)
    fastest = float(np.max(np.abs(eigs)))
    bound = _max_stable_dt(eigs)
    if isinstance(mode, Continuous) and dt > bound:
        msg = (
            f"dt = {dt:g} s is outside RK4's stability region for these gains: the fastest "
            f"closed-loop eigenvalue has |lambda| = {fastest:.4g} 1/s, so dt must be "
            f"<= {bound:.3g} s (use a smaller dt or mode='sampled')"
        )
        if warn_only:
            warnings.warn(msg, stacklevel=2)
        else:
            raise StepSizeError(msg)
    if isinstance(mode, Sampled) and mode.ts * fastest > 2.0:
        ts = mode.ts
        warnings.warn(
            f"ts = {ts:g} s with the fastest closed-loop mode |lambda| = {fastest:.4g} 1/s "
            f"(ts*|lambda| = {ts * fastest:.2f} > 2): expect chattering or divergence",
            stacklevel=2,
        )
    return bound
