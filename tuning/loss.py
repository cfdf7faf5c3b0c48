"""The differentiable tuning loss: smoothed, normalised MIAC plus control effort.

For a batch of perturbed vessels (the sweep's variation model), per sample::

    L_i = sum_j w_j MIAC~_ij / MIAC0_j  +  lambda * (1/3) sum_j |tau|_ij / |tau|0_j

MIAC~ uses ``sqrt(e^2 + eps_j^2) - eps_j`` for |e| with ``eps_j = smoothing * MIAC0_j``:
smoothing scaled to the errors themselves (the sliding-mode errors are ~1e-4 m, so a
fixed 1e-4 floor would be as large as the signal). It differs from |e| by at most
eps_j. With the default smoothing = 0.5 % of the batch-mean MIAC, every sample's smoothed
MIAC stays within 1 % of its exact MIAC unless it is below half the batch mean (tested).
MIAC0 and |tau|0 are the batch means at the initial gains, so every term starts at 1.
The effort term keeps the optimum finite: without it, higher gains always lower the
continuous-time MIAC. The batch loss is the mean of L_i, or with ``cvar=alpha`` the
mean of the worst ``ceil(alpha * batch)`` samples (conditional value at risk).
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from tuning.space import GainSpace
from usvjax import jit
from usvjax.backend import boundaries_pay
from usvjax.config.scenario import Scenario, Setting, apply_file, setting_of, tables_of
from usvjax.experiments.variation import Samples, VariationSpec, sample
from usvjax.simulation.batching import batch_mesh, shard_batch, shared_wave_frequencies
from usvjax.simulation.modes import Mode, Sampled, check_grid, record_with_mode
from usvjax.simulation.rollout import Rollout, make_rollout
from usvjax.validation import real, strongly_typed
from usvjax.vessels.hull import PRESETS, VesselParams

__all__ = [
    "TuningSetup", "LossParts", "LossData", "Loss", "make_loss", "draw_batch", "batch_metrics",
    "evaluate",
]  # fmt: skip


@dataclass(frozen=True)
class TuningSetup:
    """Where the gains are tuned: the default is sampled control at Ts = 0.01 s on SET1.

    ``file``: a scenario (``usvjax tune --scenario``; a file's tables are parsed once, by
    :meth:`validate`); its trajectory, grid, vessel and initial state replace the fields
    left at their defaults (:func:`usvjax.config.scenario.apply_file`).
    """

    trajectory: str = "SET1"
    mode: Mode = Sampled(0.01)
    dt: float = 2e-3
    t_final: float | None = None
    preset: str = "cybership2"
    variation: VariationSpec = VariationSpec(0.2)
    file: Scenario | dict | None = None

    def setting(self) -> Setting:
        """The reference, nominal vessel and initial state (:func:`setting_of`)."""
        return setting_of(self.trajectory, self.preset, self.file)

    def validate(self) -> TuningSetup:
        """Check every field; return the scenario with its canonical trajectory name."""
        self = apply_file(self, ("trajectory", "dt", "mode", "t_final", "preset"))
        traj = self.setting().trajectory
        t_final = traj.t_final if self.t_final is None else self.t_final
        mode = check_grid(self.dt, t_final, self.mode, explicit_horizon=self.t_final is not None)
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; choose one of {sorted(PRESETS)}")
        if not isinstance(self.variation, VariationSpec):
            raise ValueError(f"variation must be a VariationSpec, got {self.variation!r}")
        return replace(self, trajectory=traj.name, mode=mode)

    def to_dict(self) -> dict:
        d = record_with_mode(self, file=None) | {"file": tables_of(self.file)}
        return {k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in d.items()}


class LossParts(NamedTuple):
    loss: jnp.ndarray
    per_sample: jnp.ndarray
    miac: jnp.ndarray  # (batch, 3) exact
    smooth_miac: jnp.ndarray  # (batch, 3)
    effort: jnp.ndarray  # (batch, 3) mean |tau|
    diverged: jnp.ndarray


def draw_batch(scenario: TuningSetup, seed: int, size: int) -> Samples:
    """``size`` perturbed scenarios from the variation model (reproducible by seed).

    Args:
        scenario: the tuning scenario (its variation model).
        seed: the draw's seed.
        size: how many.
    """
    where = scenario.setting()
    return sample(scenario.variation, where.nominal, where.eta0, where.eta_dot0, seed,
                  jnp.arange(size), fixed=where.actuators)  # fmt: skip


def _scenario_rollout(
    space: GainSpace, scenario: TuningSetup, checkpoint: bool, boundaries: bool = True
) -> Rollout:
    # the loss's smoothing eps is a value of each call (Rollout's ``smoothing``)
    return make_rollout(
        space.controller,
        scenario.setting().trajectory,
        dt=scenario.dt,
        t_final=scenario.t_final,
        mode=scenario.mode,
        checkpoint=checkpoint,
        fusion_boundaries=boundaries,
    )


def _batched(rollout: Rollout):
    """``run(gains, plants, model, dists, eta0s, eta_dot0s)`` over a batch of samples.

    The gains are copied to every batch member (``in_axes=0``), not shared
    (``in_axes=None``): a shared input's cotangent is a sum over the batch at every use in
    every step of the reverse pass, and XLA fused the work feeding each of them
    separately. Per-member copies accumulate elementwise and are summed once, after the
    scan (the operation counts are in benchmarks/README.md).
    """
    devices = jax.local_devices()

    def run(gains, plants, model, dists, eta0s, eta_dot0s, smoothing=None):
        n = eta0s.shape[0]
        copies = jax.tree_util.tree_map(lambda g: jnp.broadcast_to(g, (n, *jnp.shape(g))), gains)
        # a batch of the variation model's seas shares its wave frequencies
        dists, dist_axes = shared_wave_frequencies(dists)

        def one(*args):
            return rollout(*args, smoothing=smoothing)

        batched = jax.vmap(one, in_axes=(0, 0, None, dist_axes, 0, 0))
        if len(devices) > 1 and n % len(devices) == 0:
            # every device takes an equal share of the batch (all cores on a CPU, where
            # usvjax.devices gives one device per core); shard_map's transpose sums
            # nothing across devices, since the gains are per-member copies
            batched = shard_batch(batched, (0, 0, None, dist_axes, 0, 0), batch_mesh(devices))
        return batched(copies, plants, model, dists, eta0s, eta_dot0s)

    return run


@functools.lru_cache(maxsize=16)
def _exact_program(rollout: Rollout, devices: tuple):
    # One compiled exact-metrics program per configuration (a Rollout compares by
    # value): make_loss and every evaluate() of a run, before and after, share it.
    return jit(_batched(rollout))


def _exact(space: GainSpace, scenario: TuningSetup, batch: int):
    # forward only: the boundaries where the batch is wide enough for them to pay
    rollout = _scenario_rollout(space, scenario, False, boundaries_pay(batch))
    return _exact_program(rollout, tuple(jax.local_devices()))


class LossData(NamedTuple):
    """Every number of a tuning loss: the arguments of its programs (:class:`Loss`)."""

    base: Any  # the gain pytree: the gains not tuned, and where the tuned ones start
    batch: Samples
    model: VesselParams  # the controller's nominal vessel
    miac0: jnp.ndarray  # (3,) batch-mean MIAC at the starting gains
    tau0: jnp.ndarray  # (3,) batch-mean |tau| there
    eps: jnp.ndarray  # (3,) the |e| smoothing of MIAC~
    weights: jnp.ndarray  # (3,) w_j
    effort_weight: jnp.ndarray  # () lambda


@dataclass(frozen=True, eq=False)
class Loss:
    """``loss(theta) -> (loss, LossParts)``: :attr:`fn` at the values :attr:`data`.

    ``fn(theta, data)`` is pure and depends on the structure alone: the controller, which
    gains are tuned and their bounds, the scenario's rollout, the batch size and ``cvar``.
    A process builds one per structure, so runs with another seed, batch of the same size,
    starting gains, smoothing or weights share its programs (:meth:`value_and_grad`,
    :meth:`value`, :meth:`values`), and JAX's persistent cache shares them across
    processes.
    """

    fn: Callable[[Any, Any], tuple]
    data: Any  # LossData (a guidance law's loss: tuning.path_tune.PathLossData)

    def __call__(self, theta):
        return self.fn(theta, self.data)

    def jitted(self):
        """``theta -> (loss, parts)``, compiled once per structure."""
        return self._bound("call")

    def value_and_grad(self):
        """``theta -> ((loss, LossParts), d loss / d theta)``, compiled once per structure."""
        return self._bound("value_and_grad")

    def value(self):
        """``theta -> loss``, compiled once per structure."""
        return self._bound("value")

    def values(self):
        """``thetas (k, n) -> losses (k,)``, one batched call, compiled once per structure."""
        return self._bound("values")

    def _bound(self, kind: str):
        program = _program(self.fn, kind)
        return lambda theta: program(theta, self.data)


_TRANSFORMS = {
    "call": lambda fn: fn,
    "value_and_grad": lambda fn: jax.value_and_grad(fn, has_aux=True),
    "value": lambda fn: lambda theta, data: fn(theta, data)[0],
    "values": lambda fn: jax.vmap(lambda theta, data: fn(theta, data)[0], in_axes=(0, None)),
}


def _program(fn, kind: str):
    # kept on the structure's function: it lives as long as the process builds that loss
    programs = fn.__dict__.setdefault("_usvjax_programs", {})
    if kind not in programs:
        programs[kind] = jit(_TRANSFORMS[kind](fn))
    return programs[kind]


#: One loss function per structure (:func:`_loss_fn`), the latest few (each holds its
#: compiled programs).
_LOSS_FNS: dict = {}
_MAX_LOSS_FNS = 16
_LOSS_FNS_LOCK = threading.Lock()  # a study builds its variants' losses on threads


def _loss_fn(space: GainSpace, rollout: Rollout, n_worst: int):
    """The pure ``fn(theta, data)`` of this structure (:class:`Loss`), built once."""
    # what fn reads of the space besides its base (data.base stands in for that)
    key = (
        space.controller, space.tuned, jax.tree_util.tree_structure(space.base),
        tuple((k, tuple(map(float, v))) for k, v in sorted(space.bounds.items())),
        rollout, n_worst,
    )  # fmt: skip
    with _LOSS_FNS_LOCK:
        if key in _LOSS_FNS:
            return _LOSS_FNS[key]
    run = _batched(rollout)

    def fn(theta, data: LossData):
        # the space's starting gains are values: data.base in place of space.base
        gains = replace(space, base=data.base).to_gains(theta)
        b = data.batch
        m = run(gains, b.plant, data.model, b.dist, b.eta0, b.eta_dot0, smoothing=data.eps)
        tracking = jnp.sum(data.weights * m.smooth_miac / data.miac0, axis=1)
        effort = jnp.mean(m.mean_abs_tau / data.tau0, axis=1)
        per_sample = tracking + data.effort_weight * effort
        worst = jnp.sort(per_sample)[-n_worst:]
        loss = jnp.mean(worst)
        return loss, LossParts(loss, per_sample, m.miac, m.smooth_miac, m.mean_abs_tau, m.diverged)

    with _LOSS_FNS_LOCK:
        if key not in _LOSS_FNS and len(_LOSS_FNS) >= _MAX_LOSS_FNS:
            del _LOSS_FNS[next(iter(_LOSS_FNS))]  # the oldest
        return _LOSS_FNS.setdefault(key, fn)


def make_loss(
    space: GainSpace,
    scenario: TuningSetup,
    batch: Samples,
    *,
    weights=(1.0, 1.0, 1.0),
    effort_weight: float = 1.0,
    smoothing: float = 0.005,
    cvar: float | None = None,
    checkpoint: bool = True,
):
    """Return ``(loss, info)``: the :class:`Loss` ``loss(theta) -> (loss, LossParts)``, pure
    and unjitted, its programs one per structure (every number here is a value of it).

    ``info`` holds the normalisers (MIAC0, |tau|0, eps) measured at the initial gains.

    Args:
        space: the gain space.
        scenario: the tuning scenario.
        batch: the vessels (:func:`draw_batch`).
        weights: per-axis weights of the MIAC terms.
        effort_weight: weight of the control-effort term.
        smoothing: the |e| smoothing eps, relative to each axis's initial MIAC.
        cvar: average the worst fraction of the batch (CVaR) instead of the mean; None for the mean.
        checkpoint: ``jax.checkpoint`` each step (memory independent of the stages).
    """
    real(smoothing, "smoothing", positive=True)
    real(effort_weight, "effort_weight", nonnegative=True)
    if cvar is not None and not (0 < real(cvar, "cvar") <= 1):
        raise ValueError(f"cvar must be in (0, 1], got {cvar}")
    if len(weights) != 3:
        raise ValueError(f"weights must be three numbers, got {weights!r}")
    for w_j in weights:
        real(w_j, "weights", nonnegative=True)
    model = scenario.setting().nominal
    exact = _exact(space, scenario, batch.index.shape[0])
    m0 = exact(space.base, batch.plant, model, batch.dist, batch.eta0, batch.eta_dot0)
    diverged = np.asarray(m0.diverged)
    if bool(np.any(diverged)):
        first = float(np.min(np.asarray(m0.t_diverged)[diverged]))
        raise ValueError(
            f"the starting gains of {space.controller.name} diverge on {int(diverged.sum())} "
            f"of the {diverged.size} vessels of the batch (the first at t = {first:.3g} s): "
            "start from gains that hold (--gains) or narrow --variation"
        )
    miac0 = np.mean(np.asarray(m0.miac), axis=0)
    tau0 = np.mean(np.asarray(m0.mean_abs_tau), axis=0)
    eps = tuple(float(smoothing * x) for x in miac0)
    n_worst = (
        batch.index.shape[0] if cvar is None else max(1, math.ceil(cvar * batch.index.shape[0]))
    )
    rollout = _scenario_rollout(space, scenario, checkpoint)
    # strongly typed: a gain given as a Python number would otherwise compile again
    data = strongly_typed(LossData(space.base, batch, model, *(
        jnp.asarray(np.asarray(v, dtype=float)) for v in (miac0, tau0, eps, weights, effort_weight)
    )))  # fmt: skip
    loss = Loss(_loss_fn(space, rollout, n_worst), data)
    info = {
        "miac0": miac0.tolist(),
        "effort0": tau0.tolist(),
        "eps": list(eps),
        "weights": list(map(float, weights)),
        "effort_weight": effort_weight,
        "smoothing": smoothing,
        "cvar": cvar,
        "batch": int(batch.index.shape[0]),
    }
    return loss, info


def batch_metrics(space: GainSpace, scenario: TuningSetup, batch: Samples, theta):
    """Exact metrics of every vessel of ``batch`` for gains ``theta`` (leading batch axis).

    Args:
        space: the gain space.
        scenario: the scenario.
        batch: the vessels (:func:`draw_batch`).
        theta: the unconstrained gains.
    """
    model = scenario.setting().nominal
    fn = _exact(space, scenario, batch.index.shape[0])
    gains = space.to_gains(jnp.asarray(theta))
    return fn(gains, batch.plant, model, batch.dist, batch.eta0, batch.eta_dot0)


def evaluate(space: GainSpace, scenario: TuningSetup, batch: Samples, theta) -> dict:
    """Exact (non-smoothed) MIAC and effort per axis, batch means, for gains ``theta``.

    Args:
        space: the gain space.
        scenario: the tuning scenario.
        batch: the vessels (:func:`draw_batch`).
        theta: the unconstrained gains.
    """
    m = batch_metrics(space, scenario, batch, theta)
    ok = ~np.asarray(m.diverged)

    # Means over the vessels that did not diverge (None if all did); n_diverged says how
    # many are left out, and every table shows it beside the means.
    def mean(x):
        return np.mean(x[ok], axis=0).tolist() if ok.any() else [None, None, None]

    return {
        "miac": mean(np.asarray(m.miac)),
        "effort": mean(np.asarray(m.mean_abs_tau)),
        "n_diverged": int((~ok).sum()),
        "n": int(ok.size),
    }
