"""One tuning run end to end: train/held-out sets, optimiser(s), evaluation, files, figures."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import jax.numpy as jnp

import usvjax
from tuning.loss import TuningSetup, draw_batch, evaluate, make_loss
from tuning.optimise import AdamConfig, adam_tune, cmaes_tune, random_search
from tuning.space import GainSpace
from usvjax import check_step_size
from usvjax.config.gains import gains_to_json
from usvjax.experiments.runfiles import (
    check_manifest,
    dumps,
    prepare_output_folder,
    save_figure,
    write_json,
)
from usvjax.simulation.metrics import AXES
from usvjax.validation import dtype_name, float32_allowed, integer, real
from usvjax.validation import seed as check_seed

__all__ = ["tune", "METHODS", "HELDOUT_SEED_OFFSET"]

METHODS = ("adam", "cmaes", "random", "compare")
#: Held-out scenarios come from seed + this offset: never the training samples.
HELDOUT_SEED_OFFSET = 10_000
#: Largest training or held-out batch (each is one vmapped, differentiated program).
MAX_BATCH = 2**16
MANIFEST = "tune.json"
CHECKPOINT = "adam_state.npz"


def _change(after, before):
    """Per-axis change in percent; None where either side is None (all diverged)."""
    return [
        None if a is None or b is None else 100 * (a / b - 1)
        for a, b in zip(after, before, strict=True)
    ]


def _within(history, target):
    """Rollouts spent until the running best first came within ``target``."""
    for best, n in zip(history.best_loss, history.rollouts, strict=True):
        if best <= target:
            return n
    return None


def tune(
    controller: str = "C4",
    *,
    scenario: TuningSetup | None = None,
    method: str = "adam",
    iters: int = 100,
    batch: int = 32,
    heldout: int = 64,
    seed: int = 0,
    out=None,
    tuned=None,
    bounds=None,
    effort_weight: float = 1.0,
    cvar: float | None = None,
    lr: float = 0.05,
    progress: bool = True,
    figures: bool = True,
    base=None,
) -> dict:
    """Tune ``controller``'s gains; write results to ``out`` (if given); return the summary.

    Every argument is checked (types, finiteness, signs, the RK4 step size of the
    initial gains, float32) before ``out`` is created or any rollout compiled. ``out``
    records the run's configuration in ``tune.json``; a folder holding another run is
    refused, and the Adam checkpoint resumes only a run of the same configuration.

    Args:
        controller: the controller's label or Controller.
        scenario: where the gains are tuned (:class:`~tuning.loss.TuningSetup`); None for
            sampled control at Ts = 0.01 s on SET1.
        method: ``"adam"``, ``"cmaes"``, ``"random"`` or ``"compare"`` (all three, the
            gradient-free ones at Adam's wall-clock budget).
        iters: Adam iterations (and the most generations of the others).
        batch: perturbed vessels in the training batch.
        heldout: vessels of the held-out set (seed + ``HELDOUT_SEED_OFFSET``).
        seed: the training batch's seed.
        out: the run folder (``tune.json``, ``adam_state.npz``, ``gains.json``,
            ``history.json``, ``summary.json``, ``loss_curves.png``); None writes nothing.
        tuned: names of the gains to tune; None for the controller's default set.
        bounds: optional ``{gain: (lo, hi)}`` box bounds, ``0 < lo < hi``.
        effort_weight: weight of the control-effort term (>= 0).
        cvar: tune the mean of the worst ``cvar`` fraction of the batch; None for the mean.
        lr: Adam's initial learning rate (> 0).
        progress: progress bars on stderr.
        figures: write the loss curves.
        base: the starting gains; None for the paper's.

    Returns:
        The summary dict (also ``summary.json``): per method, held-out MIAC and effort
        before and after, with the number of diverged held-out vessels, and the gains.

    Raises:
        ValueError: a bad argument (named in one line), a ``dt`` outside RK4's
            stability region, or a folder holding another tuning run.
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    batch = integer(batch, "batch", minimum=1, maximum=MAX_BATCH)
    heldout = integer(heldout, "heldout", minimum=1, maximum=MAX_BATCH)
    check_seed(seed)
    check_seed(seed + HELDOUT_SEED_OFFSET, f"seed + {HELDOUT_SEED_OFFSET} (held-out seed)")
    real(effort_weight, "effort_weight", nonnegative=True)
    if cvar is not None and not (0 < real(cvar, "cvar") <= 1):
        raise ValueError(f"cvar must be in (0, 1], got {cvar}")
    adam_cfg = AdamConfig(iters=iters, lr=lr).validate()
    scenario = (scenario or TuningSetup()).validate()
    space = GainSpace.create(controller, tuned=tuned, bounds=bounds, base=base)
    float32_allowed(space.controller)
    setting = scenario.setting()
    check_step_size(
        space.controller, setting.trajectory, space.base, setting.nominal, scenario.dt,
        scenario.mode,
    )  # fmt: skip
    manifest = json.loads(
        dumps(
            {
                "controller": space.controller.name, "method": method, "iters": iters,
                "batch": batch, "heldout": heldout, "seed": seed, "tuned": space.labels(),
                "bounds": {k: list(v) for k, v in space.bounds.items()},
                "base_gains": gains_to_json(space.base), "effort_weight": effort_weight,
                "cvar": cvar, "lr": lr, "scenario": scenario.to_dict(),
                "dtype": dtype_name(), "usvjax_version": usvjax.__version__,
            }
        )
    )  # fmt: skip
    if out is not None:  # a folder of another run is refused before any work, read-only
        if Path(out).exists() and not Path(out).is_dir():
            raise ValueError(f"output folder {str(out)!r} exists and is not a folder")
        check_manifest(Path(out) / MANIFEST, manifest, "tuning run")
    t_start = time.perf_counter()
    train = draw_batch(scenario, seed, batch)
    test = draw_batch(scenario, seed + HELDOUT_SEED_OFFSET, heldout)
    # the last checks (the starting gains hold on the batch) before anything is written
    loss_fn, info = make_loss(space, scenario, train, effort_weight=effort_weight, cvar=cvar)
    heldout_loss_fn, _ = make_loss(space, scenario, test, effort_weight=effort_weight, cvar=cvar)
    out = None if out is None else prepare_output_folder(out)
    if out is not None and not check_manifest(out / MANIFEST, manifest, "tuning run"):
        write_json(out / MANIFEST, manifest)
    heldout_loss = heldout_loss_fn.value()
    theta0 = space.initial()

    histories = {}
    if method in ("adam", "compare"):
        state = None if out is None else out / CHECKPOINT
        histories["adam"] = adam_tune(
            loss_fn, theta0, adam_cfg, batch, state_path=state, manifest=manifest,
            progress=progress,
        )  # fmt: skip
    budget = histories["adam"].wall_s[-1] if "adam" in histories else None
    if method in ("cmaes", "compare"):
        histories["cmaes"] = cmaes_tune(
            loss_fn,
            theta0,
            budget or math.inf,
            batch,
            seed=seed,
            max_iters=iters,
            progress=progress,
        )
    if method in ("random", "compare"):
        histories["random"] = random_search(
            loss_fn,
            theta0,
            budget or math.inf,
            batch,
            seed=seed,
            max_iters=iters,
            progress=progress,
        )

    before = evaluate(space, scenario, test, theta0)
    best_overall = min(h.best_loss[-1] for h in histories.values())
    results = {}
    for name, h in histories.items():
        theta = jnp.asarray(h.best_theta)
        after = evaluate(space, scenario, test, theta)
        results[name] = {
            "train_loss_initial": h.loss[0] if name == "adam" else float(loss_fn.value()(theta0)),
            "train_loss_final": h.best_loss[-1],
            "heldout_loss_initial": float(heldout_loss(theta0)),
            "heldout_loss_final": float(heldout_loss(theta)),
            "heldout_before": before,
            "heldout_after": after,
            "miac_change_percent": _change(after["miac"], before["miac"]),
            "effort_change_percent": _change(after["effort"], before["effort"]),
            "wall_s": h.wall_s[-1],
            "rollouts": h.rollouts[-1],
            "iterations": len(h.loss),
            "rejected_steps": h.rejected,
            "rollouts_to_within_5pct_of_best": _within(h, 1.05 * best_overall),
            "gains": space.to_json(theta),
        }
    primary = "adam" if "adam" in results else next(iter(results))
    summary = {
        "controller": space.controller.name,
        "method": method,
        "primary": primary,
        "scenario": scenario.to_dict(),
        "tuned": space.labels(),
        "seed": seed,
        "loss_info": info,
        "results": results,
        "best_training_loss_found": best_overall,
        "wall_s_total": time.perf_counter() - t_start,
    }
    if out is not None:
        write_json(out / "gains.json", {space.controller.name: results[primary]["gains"]})
        write_json(out / "history.json", {k: h.to_dict() for k, h in histories.items()})
        write_json(out / "summary.json", summary)
        if figures:
            _figures(histories, out)
    return summary


def _figures(histories, out: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for name, h in histories.items():
        axes[0].plot(h.wall_s, h.best_loss, label=name)
        axes[1].plot(h.rollouts, h.best_loss, label=name)
    axes[0].set(xlabel="wall time [s]", ylabel="best training loss so far")
    axes[1].set(xlabel="rollouts", ylabel="best training loss so far", xscale="log")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend()
    fig.tight_layout()
    save_figure(fig, out / "loss_curves.png")
    plt.close(fig)


def print_table(summary: dict, file=None) -> None:
    """Before/after on the held-out set, per method (on ``file``, default stdout).

    Args:
        summary: the tuning summary (:func:`tune`'s result).
        file: where to print (default stdout).
    """
    file = sys.stdout if file is None else file

    def num(v, fmt):
        return "n/a" if v is None else format(v, fmt)

    for name, r in summary["results"].items():
        b, a = r["heldout_before"], r["heldout_after"]
        print(
            f"\n{summary['controller']} tuned by {name}: {r['iterations']} iterations, "
            f"{r['rollouts']} rollouts, {r['wall_s']:.0f} s; held-out loss "
            f"{num(r['heldout_loss_initial'], '.4g')} -> {num(r['heldout_loss_final'], '.4g')}; "
            f"diverged held-out vessels {b['n_diverged']}/{b['n']} (paper gains), "
            f"{a['n_diverged']}/{a['n']} (tuned); means over the others",
            file=file,
        )
        print(
            "| axis | MIAC paper gains | MIAC tuned | change | effort paper | effort tuned |"
            " change |",
            file=file,
        )
        print("|---|---|---|---|---|---|---|", file=file)
        for j, ax in enumerate(AXES):
            print(
                f"| {ax} | {num(b['miac'][j], '.3e')} | {num(a['miac'][j], '.3e')} | "
                f"{num(r['miac_change_percent'][j], '+.1f')} % | {num(b['effort'][j], '.4g')} | "
                f"{num(a['effort'][j], '.4g')} | {num(r['effort_change_percent'][j], '+.1f')} % |",
                file=file,
            )
