"""Fitting a vessel's coefficients to logged runs: equation error, then simulation error.

1. **Equation error** (a linear least-squares start). The residual of (7) at every
   sample, ``M' nu_dot + C'(nu) nu + D'(nu) nu - tau``, with ``nu_dot`` by central
   differences of the logged velocity, is affine in every coefficient of
   :class:`~usvjax.vessels.hull.VesselParams` (mass, added mass, linear and quadratic
   damping), so one Gauss-Newton step from any start is its least-squares solution.
   Samples where an input jumps (a step of a piecewise-constant command: its change
   more than ten times the run's median change) are left out, since a central
   difference across the jump is not the acceleration at either side.
2. **Simulation error** by multiple shooting: the runs are cut into windows of W
   samples, each simulated from its own start (:func:`~usvjax.identification.
   replay.replay`, batched with ``vmap``), and the weighted differences of the simulated
   and measured ``(u, v, r)`` are minimised by Levenberg-Marquardt, the Jacobian by
   ``jacfwd`` through the simulator. Each window's start velocity is fitted beside the
   coefficients, its first sample a measurement like the others: started from the
   measured (noisy) sample itself, a window's whole error would follow that sample's
   noise, and the fit would bend the damping to absorb it (an errors-in-variables bias,
   largest in the weakly excited sway). The normal equations keep their block
   structure: each window's three start values are eliminated in closed form (a 3x3
   block per window), so the cost stays that of the coefficients' Jacobian. Bounds
   project each coefficient's step; a Gaussian prior ``(mean, std)`` on a coefficient
   adds the residual ``(theta - mean) / std``.
3. **Uncertainty**: the coefficients' covariance at the optimum, a sandwich
   ``S^-1 (J~^T Sigma J~) S^-1`` (:func:`_sandwich`): ``J~`` their Jacobian with what the
   window starts absorb taken out, ``S = J~^T J~`` and ``Sigma`` the residual variance
   of each channel (u, v and r are measured with their own noise, which one weight per
   channel does not equalise); its standard errors and correlations.
   ``tests/identification/test_identify.py`` checks on synthetic runs that they cover
   the truth as standard errors should.

The coefficients are searched as ``x_i = x0_i + scale_i p_i`` (``scale_i = |x0_i|``, or 1
for a start at zero) so that the steps are well scaled across units.
"""

from __future__ import annotations

import functools
import sys
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.identification.inputs import InputModel
from usvjax.identification.logs import Log
from usvjax.identification.open_loop import replay
from usvjax.vec3 import Vec3
from usvjax.vessels.hull import VesselParams, coriolis_times, damping_times, mass_times

__all__ = ["FitResult", "equation_error", "fit_simulation_error", "windows_of"]


class FitResult(NamedTuple):
    """What a fit found (module docstring).

    Attributes:
        names: the fitted coefficients.
        values, stderr: their values and standard errors.
        corr: their correlation matrix.
        cost: ``(iters + 1,)`` half the sum of squared weighted residuals, per iteration.
        n_residuals: the number of residuals (windows x samples x 3).
        vessel: the vessel with the fitted values.
        coefficients: the input model's coefficients (fitted where freed).
    """

    names: tuple[str, ...]
    values: np.ndarray
    stderr: np.ndarray
    corr: np.ndarray
    cost: np.ndarray
    n_residuals: int
    vessel: object
    coefficients: dict = {}


def _with(vessel, names, x, coefficients=None):
    """``vessel`` with the fitted values of its own fields; with ``coefficients`` (the
    input model's), ``(vessel, coefficients)`` with theirs too."""
    own = {n: x[i] for i, n in enumerate(names) if n in vessel._fields}
    if coefficients is None:
        return vessel._replace(**own)
    theirs = {n: x[i] for i, n in enumerate(names) if n not in vessel._fields}
    return vessel._replace(**own), {**coefficients, **theirs}


def _scales(vessel, names, coefficients=None):
    c = coefficients or {}
    x0 = np.array([float(getattr(vessel, n)) if n in vessel._fields else float(c[n])
                   for n in names])  # fmt: skip
    return x0, np.where(x0 != 0.0, np.abs(x0), 1.0)


def _nu_dot(log: Log) -> np.ndarray:
    """Central differences of the logged velocity (one-sided at the ends)."""
    return np.gradient(log.nu, log.step, axis=0)


def _smooth_samples(log: Log) -> np.ndarray:
    """The samples whose central difference spans no input jump (module docstring)."""
    change = np.max(np.abs(np.diff(log.inputs, axis=0)), axis=1)  # (N - 1,)
    median = np.median(change)
    jump = change > (10 * median if median > 0 else 0.0)
    ok = np.ones(len(log.t), bool)
    ok[:-1] &= ~jump  # the difference forward from k
    ok[1:] &= ~jump  # and backward
    return ok


def equation_error(vessel, model: InputModel, logs: list[Log], names: tuple[str, ...],
                   coefficients: dict | None = None):  # fmt: skip
    """The least-squares solution of the equation error over ``logs`` (module docstring).

    Args:
        vessel: the starting vessel (its other coefficients are held).
        model: the input model of the logs.
        logs: the training runs.
        names: the coefficients to fit (fields of ``vessel``, or with ``coefficients``
            keys of it).
        coefficients: None, or the input model's coefficients at the start (names may
            then free them too).

    Returns:
        The vessel with the fitted values; with ``coefficients``, ``(vessel,
        coefficients)``.
    """
    keep = [_smooth_samples(g) for g in logs]
    nu = np.vstack([g.nu[k] for g, k in zip(logs, keep, strict=True)])
    nu_dot = np.vstack([_nu_dot(g)[k] for g, k in zip(logs, keep, strict=True)])
    ins = np.vstack([g.inputs[k] for g, k in zip(logs, keep, strict=True)])
    c0 = model.coefficients if coefficients is None else coefficients
    x0, scale = _scales(vessel, names, c0)
    res, jac = _equation_programs(model.structure(), tuple(names))
    data = (vessel, c0, x0, scale, nu, nu_dot, ins)
    # affine in VesselParams' coefficients (one step is the solution); a few Gauss-Newton
    # steps where the vessel's forces are not (MMG's propeller and rudder); each axis's
    # residual per its size at the start, so that surge does not outweigh yaw
    p = np.zeros(len(names))
    start = np.asarray(res(p, *data, np.ones(3))).reshape(-1, 3)
    size = np.maximum(np.std(start, axis=0), 1e-9 * np.max(np.std(start, axis=0)))
    linear = isinstance(vessel, VesselParams) and all(n in vessel._fields for n in names)
    for _ in range(1 if linear else 5):
        r0, J = res(p, *data, size), jac(p, *data, size)
        p = p + np.linalg.lstsq(np.asarray(J), -np.asarray(r0), rcond=None)[0]
    return _with(vessel, names, jnp.asarray(x0 + scale * p), coefficients)


@functools.lru_cache(maxsize=16)
def _equation_programs(model: InputModel, names: tuple[str, ...]):
    """The equation error's residual and its Jacobian, one program each per input model
    and free coefficients: the vessel, the data and the start are their arguments, so
    that another fit of the same structure compiles nothing (eagerly, each operation
    on the data would be a program of its own)."""

    def residual(p, vessel, c0, x0, scale, nu, nu_dot, ins, force_scale):
        v, c = _with(vessel, names, x0 + scale * p, c0)

        def one(n, nd, u):
            n, nd = Vec3.of(n), Vec3.of(nd)
            if hasattr(v, "equation_residual"):  # a vessel with its own actuators (MMG)
                return jnp.stack(list(v.equation_residual(n, nd, u)))
            lhs = mass_times(v, nd) + coriolis_times(v, n, n) + damping_times(v, n, n)
            return jnp.stack(list(lhs)) - jnp.stack(list(model.force(u, c)))

        return (jax.vmap(one)(nu, nu_dot, ins) / force_scale).ravel()

    return jax.jit(residual), jax.jit(jax.jacfwd(residual))


@functools.lru_cache(maxsize=16)
def _shooting_programs(model: InputModel, names: tuple[str, ...], substeps: int, hold: str):
    """The windows' residuals with their Jacobians, and the cost, one program each per
    input model, free coefficients, substeps and hold: the data, the start, the weights
    and the sample interval are their arguments.

    Returns:
        ``res_jac(p, d, *data)`` (residuals ``(G, 3W)`` and their Jacobians in ``p`` and
        ``d``) and ``cost_of(p, d, *data)``; ``data = (inputs, eta0, nu0, nu, vessel, c0,
        x0, scale, weights, start_scale, step)``.
    """

    def window_residual(p, d, u, e, n, meas, vessel, c0, x0, scale, w, start_scale, step):
        # one window from its corrected start; its first sample is measured too
        v, c = _with(vessel, names, x0 + scale * p, c0)
        sim = replay(v, model, u, e, n + start_scale * d, step, substeps, hold, c)[1]
        return ((sim - meas) * w).ravel()

    axes = (None, 0, 0, 0, 0, 0, *[None] * 7)  # a window's start and data; shared the rest
    batched = jax.vmap(window_residual, in_axes=axes)
    jac = jax.vmap(jax.jacfwd(window_residual, argnums=(0, 1)), in_axes=axes)
    res_jac = jax.jit(lambda p, d, *data: (batched(p, d, *data), *jac(p, d, *data)))
    cost_of = jax.jit(lambda p, d, *data: 0.5 * jnp.sum(batched(p, d, *data) ** 2))
    return res_jac, cost_of


def windows_of(logs: list[Log], length: int):
    """``(inputs (B, W, k), eta0 (B, 3), nu0 (B, 3), nu (B, W, 3))`` of the windows of
    ``length`` samples that fit in each run (consecutive windows share their end sample)."""
    ins, e0, n0, nus = [], [], [], []
    for g in logs:
        for s in range(0, len(g.t) - length + 1, length - 1):
            w = g.window(s, length)
            ins.append(w.inputs)
            e0.append(w.eta[0])
            n0.append(w.nu[0])
            nus.append(w.nu)
    if not ins:
        raise ValueError(f"no run is {length} samples long: shorten the window")
    return tuple(jnp.asarray(np.stack(a)) for a in (ins, e0, n0, nus))


def _solve_blocks(At, Atd, Add, gt, gd, lam):
    """The damped Gauss-Newton step of the fit's block system (module docstring, step 2):
    ``[[At, Atd_g], [Atd_g^T, Add_g]] [dt; dd_g] = -[gt; gd_g]`` with every diagonal
    scaled by ``1 + lam``, solved by eliminating each window's start (its 3x3 block).

    Args:
        At: ``(K, K)``; Atd: ``(G, K, 3)``; Add: ``(G, 3, 3)``; gt: ``(K,)``; gd: ``(G, 3)``.
        lam: the Levenberg-Marquardt damping.
    """

    def damp(A):  # Marquardt's scaling: each diagonal entry times 1 + lam
        eye = np.eye(A.shape[-1])
        return A + lam * (A * eye + 1e-12 * eye)

    D_inv = np.linalg.inv(damp(Add))  # (G, 3, 3)
    S = damp(At) - np.einsum("gki,gij,glj->kl", Atd, D_inv, Atd)
    rhs = gt - np.einsum("gki,gij,gj->k", Atd, D_inv, gd)
    dt = -np.linalg.solve(S, rhs)
    dd = -np.einsum("gij,gj->gi", D_inv, gd + np.einsum("gki,k->gi", Atd, dt))
    return dt, dd


def fit_simulation_error(
    vessel, model: InputModel, logs: list[Log], names: tuple[str, ...], *, window: int,
    substeps: int, hold: str = "zoh", iters: int = 20, bounds=None, priors=None,
    weights=None, progress: bool = False, coefficients: dict | None = None,
) -> FitResult:  # fmt: skip
    """Multiple-shooting Levenberg-Marquardt (module docstring, steps 2 and 3).

    Args:
        vessel: the start (e.g. :func:`equation_error`'s result).
        model: the input model.
        logs: the training runs, one sample interval.
        names: the coefficients to fit.
        window: samples per window, >= 2.
        substeps: RK4 steps per sample.
        hold: ``"zoh"`` or ``"linear"``.
        iters: Levenberg-Marquardt iterations.
        bounds: ``{name: (lo, hi)}``.
        priors: ``{name: (mean, std)}``.
        weights: ``(3,)`` per-channel weights of the ``(u, v, r)`` residuals (default:
            1 / the training runs' standard deviation of each).
        progress: a line per iteration on stderr.
        coefficients: the input model's coefficients at the start (None: its defaults);
            ``names`` may free them beside the vessel's.
    """
    bounds, priors = dict(bounds or {}), dict(priors or {})
    c0 = dict(model.coefficients if coefficients is None else coefficients)
    step = logs[0].step
    ins, eta0, nu0, nu_meas = windows_of(logs, window)
    if weights is None:
        std = np.std(np.vstack([g.nu for g in logs]), axis=0)
        weights = 1.0 / np.where(std > 0, std, 1.0)
    w = jnp.asarray(weights, dtype=float)
    start_scale = 1e-2 / w  # a window start's correction, in hundredths of the spread
    x0, scale = _scales(vessel, names, c0)
    prior_idx = np.array([i for i, n in enumerate(names) if n in priors], dtype=int)
    prior_mean = np.array([priors[names[i]][0] for i in prior_idx])
    prior_std = np.array([priors[names[i]][1] for i in prior_idx])
    lo = np.array([bounds.get(n, (-np.inf, np.inf))[0] for n in names])
    hi = np.array([bounds.get(n, (-np.inf, np.inf))[1] for n in names])

    res_jac, cost_of = _shooting_programs(model.structure(), tuple(names), int(substeps), hold)
    data = (ins, eta0, nu0, nu_meas, vessel, c0, jnp.asarray(x0), jnp.asarray(scale), w,
            start_scale, jnp.asarray(step, dtype=float))  # fmt: skip

    def prior_residual(p):
        return (x0[prior_idx] + scale[prior_idx] * p[prior_idx] - prior_mean) / prior_std

    def total_cost(p, d):
        return float(cost_of(jnp.asarray(p), jnp.asarray(d), *data)) + 0.5 * float(
            np.sum(prior_residual(p) ** 2))  # fmt: skip

    # the priors' residuals are linear in p: their Jacobian is a constant
    Jp = np.zeros((len(prior_idx), len(names)))
    Jp[np.arange(len(prior_idx)), prior_idx] = scale[prior_idx] / prior_std

    def linearise(p, d):
        r, Jt, Jd = (np.asarray(a) for a in res_jac(jnp.asarray(p), jnp.asarray(d), *data))
        return r, Jt, Jd, prior_residual(p)

    G = ins.shape[0]
    p = np.clip(np.zeros(len(names)), (lo - x0) / scale, (hi - x0) / scale)
    d = np.zeros((G, 3))
    lam, costs = 1e-3, []
    r, Jt, Jd, rp = linearise(p, d)
    cost = total_cost(p, d)
    costs.append(cost)
    for it in range(iters):
        At = np.einsum("gmk,gml->kl", Jt, Jt) + Jp.T @ Jp
        Atd, Add = np.einsum("gmk,gmi->gki", Jt, Jd), np.einsum("gmi,gmj->gij", Jd, Jd)
        gt = np.einsum("gmk,gm->k", Jt, r) + Jp.T @ rp
        gd = np.einsum("gmi,gm->gi", Jd, r)
        while True:
            dt, dd = _solve_blocks(At, Atd, Add, gt, gd, lam)
            trial = np.clip(p + dt, (lo - x0) / scale, (hi - x0) / scale)
            c = total_cost(trial, d + dd)
            if np.isfinite(c) and c < cost:
                p, d, cost, lam = trial, d + dd, c, max(lam / 3, 1e-9)
                break
            lam *= 4
            if lam > 1e10:
                break
        costs.append(cost)
        if progress:
            print(f"identify: iteration {it + 1}/{iters}, cost {cost:.6g}", file=sys.stderr)
        if lam > 1e10:
            break
        r, Jt, Jd, rp = linearise(p, d)
    # (r, Jt, Jd) are at the final (p, d): the loop linearises after every accepted step
    # and leaves without one
    cov_p = _sandwich(r, Jt, Jd, Jp, n_free=len(names) + 3 * G)
    cov = cov_p * np.outer(scale, scale)
    stderr = np.sqrt(np.maximum(np.diag(cov), 0.0))
    denom = np.outer(stderr, stderr)
    corr = np.where(denom > 0, cov / np.where(denom > 0, denom, 1.0), 0.0)
    values = x0 + scale * p
    fitted, c = _with(vessel, names, jnp.asarray(values), c0)
    c = {k: float(v) for k, v in c.items()}
    return FitResult(tuple(names), values, stderr, corr, np.asarray(costs),
                     int(r.size + rp.size), fitted, c)  # fmt: skip


def _sandwich(r, Jt, Jd, Jp, n_free: int):
    """The coefficients' covariance at the optimum (module docstring, step 3).

    Each window's start is eliminated: ``Jt~_g = Jt_g - Jd_g (Jd_g^T Jd_g)^-1 Jd_g^T Jt_g``
    is the coefficients' Jacobian with what a changed start could absorb taken out, and
    ``S = sum_g Jt~_g^T Jt~_g + Jp^T Jp`` their block of the Gauss-Newton matrix. The
    covariance is ``S^-1 (sum_g Jt~_g^T Sigma Jt~_g + Jp^T Jp) S^-1`` with ``Sigma`` the
    per-channel residual variance (u, v and r are measured with their own noise, which
    one weight per channel does not equalise; a prior's residual has variance 1).

    Args:
        r: ``(G, m)`` the windows' residuals, channels interleaved (u, v, r, u, ...).
        Jt: ``(G, m, K)`` and Jd: ``(G, m, 3)`` their Jacobians.
        Jp: ``(P, K)`` the priors' Jacobian.
        n_free: the number of fitted values (coefficients and window starts).
    """
    # (G, 3, K): what the start's least squares takes of Jt_g
    absorbed = np.linalg.pinv(np.einsum("gmi,gmj->gij", Jd, Jd)) @ np.einsum("gmi,gmk->gik", Jd, Jt)
    Jt_tilde = Jt - Jd @ absorbed
    per_channel = r.reshape(-1, 3)
    dof_share = max(1e-12, 1.0 - n_free / r.size)
    s2 = np.sum(per_channel**2, axis=0) / (per_channel.shape[0] * dof_share)
    sigma = np.tile(s2, r.shape[1] // 3)
    S = np.einsum("gmk,gml->kl", Jt_tilde, Jt_tilde) + Jp.T @ Jp
    meat = np.einsum("gmk,m,gml->kl", Jt_tilde, sigma, Jt_tilde) + Jp.T @ Jp
    S_inv = np.linalg.pinv(S)
    return S_inv @ meat @ S_inv
