"""Gradient tuning of a path-following scenario's guidance law (``usvjax tune --scenario
FILE`` with ``[guidance]``): its lookahead, ILOS gain and autopilot bandwidths.

Parameters ``theta = log(p)`` for p of :data:`TUNABLE` (positive by construction). For a
batch of vessels from the variation model (:func:`usvjax.experiments.variation.sample`: plants, d_s
scales, initial offsets and, with a sea, currents; the autopilot keeps the nominal
vessel, as in :mod:`usvjax.experiments.path_sweep`), per sample::

    J_i = mean|y_e|_i / mean|y_e|_0 + w (mean|tau_X|_i / tau_X,0 + mean|tau_N|_i / tau_N,0) / 2

normalised by the batch means at the starting values (subscript 0), so that J = 1 + w
there; the loss is the batch mean of J_i. |y_e| is the cross-track error of
:func:`~usvjax.guidance.path_following.follow_path`, differentiated through the rollout (the leg
switches are where the gradient ignores a jump). Adam as for the gains
(:func:`tuning.optimise.adam_tune`), resumable from the run folder; held-out vessels from
``seed + 1000``.
"""

from __future__ import annotations

import functools
import json
from pathlib import Path
from typing import Any, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

import usvjax
from tuning.loss import Loss
from tuning.optimise import AdamConfig, adam_tune
from usvjax.config.scenario import as_scenario
from usvjax.elements.current import current_velocity
from usvjax.experiments.path_run import path_grid
from usvjax.experiments.path_sweep import check_path_variation
from usvjax.experiments.runfiles import (
    check_manifest,
    dumps,
    prepare_output_folder,
    save_figure,
    write_json,
)
from usvjax.experiments.variation import VariationSpec, sample
from usvjax.guidance.laws import get_guidance_law
from usvjax.guidance.path_following import LAW_GAINS, GuidanceSpec, follow_path, path_of
from usvjax.validation import dtype_name, integer, real, strongly_typed
from usvjax.validation import seed as check_seed

__all__ = ["TUNABLE", "draw_vessels", "path_loss", "tune_guidance"]

TUNABLE = ("lookahead", "kappa", "gamma", "wn", "zeta", "wu")
HELDOUT_SEED_OFFSET = 1000


def _mission(file):
    sc = as_scenario(file)
    traj = sc.source["trajectory"]
    path = path_of(traj["points"], closed=traj.get("closed", False))
    start = (float(path.start[0, 0]), float(path.start[0, 1]), float(path.course[0]))
    return sc, path, path_grid(sc, path), jnp.asarray(sc.eta0 or start, float)


def draw_vessels(file, variation: VariationSpec, seed: int, size: int):
    """``(Samples, currents (size, 3))``: ``size`` vessels of the variation model around
    the file's, each with its current (the sea's draw, else the file's).

    Args:
        file: the :class:`~usvjax.config.scenario.Scenario` (or a file's tables).
        variation: the variation model.
        seed: the draw's seed.
        size: how many.
    """
    sc, _, _, eta0 = _mission(file)
    s = sample(variation, sc.plant, eta0, jnp.zeros(3), seed, jnp.arange(size))
    if s.dist.current is None:
        v_c = jnp.broadcast_to(jnp.stack(list(current_velocity(*sc.current))), (size, 3))
    else:
        v_c = s.dist.current
    return s, v_c


class PathLossData(NamedTuple):
    """The numbers of a guidance law's loss: the arguments of its programs
    (:class:`~tuning.loss.Loss`), so that another seed, a moved waypoint or another
    untuned guidance number compiles nothing."""

    plant: Any  # the batch's vessels
    ds_scale: jnp.ndarray  # (batch,) d_s scales
    current: jnp.ndarray  # (batch, 2) earth-frame currents [m/s]
    eta0: jnp.ndarray  # (batch, 3) initial poses
    scale: jnp.ndarray  # (3,) the batch means at the starting values
    effort_weight: jnp.ndarray  # () w
    path: Any  # the file's legs (a Path)
    numbers: dict  # the law's guidance numbers that are not tuned
    model: Any  # the file's model vessel, or None
    dist: Any  # the file's elements (DisturbanceParams)


def path_loss(file, kind: str, batch, tuned: tuple[str, ...], effort_weight: float = 0.1):
    """``(loss, theta0)``: the :class:`~tuning.loss.Loss` ``loss(theta) -> (loss,
    per-sample (cross, tau_X, tau_N))`` of the module docstring, pure (jit and grad apply),
    and the starting log-values.

    Args:
        file: the :class:`~usvjax.config.scenario.Scenario` (or a file's tables), with
            ``[guidance]``.
        kind: the law tuned (one of the file's, by its registered name).
        batch: ``(Samples, currents)`` of the vessels.
        tuned: the fields of :data:`TUNABLE` tuned.
        effort_weight: w, >= 0.
    """
    sc, path, (n_steps, mode), _ = _mission(file)
    specs = {g.kind: g for g in sc.guidance}
    if kind not in specs:
        raise ValueError(f"guidance law {kind!r} is not in the file's [guidance] {list(specs)}")
    spec = specs[kind]
    s, v_c = batch
    raw, fn = _path_loss_fns(spec.kind, tuple(tuned), sc.dt, n_steps, mode)
    theta0 = jnp.log(jnp.asarray([float(getattr(spec, f)) for f in tuned]))
    numbers = {f: v for f, v in spec.numbers().items() if f not in tuned}
    data = strongly_typed(PathLossData(
        s.plant, s.dist.ds_scale, v_c, s.eta0, jnp.ones(3), jnp.asarray(float(effort_weight)),
        path, numbers, sc.model, sc.dist,
    ))  # fmt: skip
    start = np.asarray(raw(theta0, data))
    if not np.all(np.isfinite(start)):
        raise ValueError(f"the {kind} law's starting values diverge on part of the batch")
    data = data._replace(scale=jnp.asarray(np.mean(start, axis=0)))
    return Loss(fn, data), theta0


@functools.lru_cache(maxsize=16)
def _path_loss_fns(kind: str, tuned: tuple[str, ...], dt: float, n_steps: int, mode):
    """``(raw, fn)`` of a guidance law's loss (:func:`path_loss`), one pair per law, tuned
    numbers, grid and mode: ``raw(theta, data)`` (jitted) the per-sample (cross, tau_X,
    tau_N), ``fn(theta, data)`` the loss, every number in ``data``."""

    def one(values, numbers, path, model, dist, plant, ds_scale, current, e0):
        polar = (jnp.hypot(current[0], current[1]), jnp.arctan2(current[1], current[0]))
        numbers = {**numbers, **dict(zip(tuned, values, strict=True))}
        m = follow_path(plant, path, GuidanceSpec(kind), dt=dt, n_steps=n_steps,
                        current=polar, ds_scale=ds_scale * dist.ds_scale, eta0=e0,
                        model=model, dist=dist, mode=mode, tuned=numbers)  # fmt: skip
        return jnp.stack([m.mean_abs_cross_track, m.mean_abs_tau[0], m.mean_abs_tau[2]])

    def raw(theta, d: PathLossData):
        shared = (jnp.exp(theta), d.numbers, d.path, d.model, d.dist)
        return jax.vmap(one, in_axes=(None,) * 5 + (0,) * 4)(*shared, d.plant, d.ds_scale,
                                                             d.current, d.eta0)  # fmt: skip

    def fn(theta, d: PathLossData):
        parts = raw(theta, d) / d.scale
        per_sample = parts[:, 0] + d.effort_weight * 0.5 * (parts[:, 1] + parts[:, 2])
        return jnp.mean(per_sample), parts * d.scale

    return jax.jit(raw), fn


def _evaluate(loss_fn: Loss, theta) -> dict:
    loss, parts = loss_fn.jitted()(theta)
    parts = np.asarray(parts)
    ok = np.all(np.isfinite(parts), axis=1)
    return {"loss": float(loss), "mean_abs_cross_track": float(np.mean(parts[ok, 0])),
            "mean_abs_tau_X": float(np.mean(parts[ok, 1])),
            "mean_abs_tau_N": float(np.mean(parts[ok, 2])),
            "n_failed": int((~ok).sum())}  # fmt: skip


def tune_guidance(
    file,
    out: str | Path,
    *,
    kind: str | None = None,
    tuned: tuple[str, ...] | None = None,
    variation: VariationSpec | None = None,
    iters: int = 50,
    lr: float = 0.05,
    batch: int = 8,
    heldout: int = 16,
    seed: int = 0,
    effort_weight: float = 0.1,
    progress: bool = True,
    figures: bool = True,
) -> dict:
    """Tune the guidance law ``kind`` of ``file`` by Adam; write ``guidance.json`` (the
    tuned ``[guidance]`` values), ``summary.json``, ``loss.png`` and the resumable state to
    ``out``.

    Args:
        file: the :class:`~usvjax.config.scenario.Scenario` (or a file's tables), with
            ``[guidance]``.
        out: the run folder.
        kind: the law, one of the file's (default: its last, "ilos" for ``["los", "ilos"]``).
        tuned: fields of :data:`TUNABLE` (default: all the law reads: ``lookahead``,
            its own gains (ILOS's ``kappa``, ALOS's ``gamma``), ``wn``, ``zeta``, ``wu``).
        variation: the vessels' variation model (default 0.2, no sea).
        iters, lr: Adam's iterations and learning rate.
        batch, heldout: training and held-out vessels.
        seed: the training batch's seed (held-out: ``seed + 1000``).
        effort_weight: w of the module docstring.
        progress: a progress bar on stderr.
        figures: write ``loss.png``.

    Returns:
        The summary: held-out loss, mean cross-track and effort before and after, the
        tuned values.
    """
    file = sc = as_scenario(file)  # parsed once here if a file's tables came
    if sc.guidance is None:
        raise ValueError("tune_guidance needs a scenario file with [guidance]")
    kind = sc.guidance[-1].kind if kind is None else get_guidance_law(kind).name
    laws = [g.kind for g in sc.guidance]
    if kind not in laws:
        raise ValueError(f"guidance law {kind!r} is not in the file's [guidance] {laws}")
    law = get_guidance_law(kind)
    unread = tuple(f for f in LAW_GAINS if f not in law.gains)
    if tuned is None:
        tuned = tuple(f for f in TUNABLE if f not in unread)
    unknown = sorted(set(tuned) - set(TUNABLE))
    if unknown or not tuned or len(set(tuned)) != len(tuned):
        raise ValueError(f"tuned guidance fields must be distinct names of {TUNABLE}, got {tuned}")
    for f in set(tuned) & set(unread):
        raise ValueError(f"{kind} does not read {f} (its gains: {list(law.gains) or 'none'})")
    variation = VariationSpec(0.2) if variation is None else variation
    check_path_variation(variation, sc)
    batch = integer(batch, "batch", minimum=1, maximum=4096)
    heldout = integer(heldout, "heldout", minimum=1, maximum=4096)
    check_seed(seed)
    check_seed(seed + HELDOUT_SEED_OFFSET, "seed + 1000 (held-out seed)")
    real(effort_weight, "effort_weight", nonnegative=True)
    adam = AdamConfig(iters=iters, lr=lr).validate()
    manifest = json.loads(dumps({
        "what": "guidance tuning", "file": sc.source, "kind": kind, "tuned": list(tuned),
        "variation": variation.to_dict(), "iters": iters, "lr": lr, "batch": batch,
        "heldout": heldout, "seed": seed, "effort_weight": effort_weight,
        "dtype": dtype_name(), "usvjax_version": usvjax.__version__,
    }))  # fmt: skip
    folder = prepare_output_folder(out)
    if not check_manifest(folder / "tune.json", manifest, "guidance tuning"):
        write_json(folder / "tune.json", manifest)
    train = draw_vessels(file, variation, seed, batch)
    test = draw_vessels(file, variation, seed + HELDOUT_SEED_OFFSET, heldout)
    loss_fn, theta0 = path_loss(file, kind, train, tuned, effort_weight)
    held_fn, _ = path_loss(file, kind, test, tuned, effort_weight)
    history = adam_tune(loss_fn, theta0, adam, batch, state_path=folder / "adam_state.npz",
                        manifest=manifest, progress=progress)  # fmt: skip
    best = jnp.asarray(history.best_theta)
    values = {f: float(v) for f, v in zip(tuned, np.exp(np.asarray(best)), strict=True)}
    spec = {g.kind: g for g in sc.guidance}[kind]
    summary = {
        "kind": kind,
        "initial": {f: float(getattr(spec, f)) for f in tuned},
        "tuned": values,
        "train_loss_initial": history.loss[0],
        "train_loss_final": history.best_loss[-1],
        "heldout_before": _evaluate(held_fn, theta0),
        "heldout_after": _evaluate(held_fn, best),
        "iterations": len(history.loss),
        "rejected_steps": history.rejected,
        "wall_s": history.wall_s[-1],
    }
    write_json(folder / "guidance.json", {"guidance": {"kind": kind, **values}})
    write_json(folder / "summary.json", summary)
    if figures:
        _loss_figure(history, summary, folder / "loss.png")
    return summary


def _loss_figure(history, summary: dict, path: Path) -> None:
    """``loss.png``: the training loss per iteration, and the held-out mean cross-track
    error before and after."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10, 3.8))
    ax.plot(history.loss, label="loss")
    ax.plot(history.best_loss, label="best so far")
    ax.set(xlabel="Adam iteration", ylabel="training loss", title=f"{summary['kind']} tuning")
    ax.grid(alpha=0.3)
    ax.legend()
    before = summary["heldout_before"]["mean_abs_cross_track"]
    after = summary["heldout_after"]["mean_abs_cross_track"]
    bx.bar(["before", "after"], [before, after], color=["tab:gray", "tab:red"])
    bx.set(ylabel="held-out mean |y_e| [m]", title="held-out vessels")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
