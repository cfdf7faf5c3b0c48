"""One tuning run end to end: train/held-out sets, optimiser(s), evaluation, files, figures."""

from __future__ import annotations

import json
import math
import sys
import time
from pathlib import Path

import jax.numpy as jnp

from tuning.loss import Scenario, draw_batch, evaluate, make_loss
from tuning.optimise import AdamConfig, adam_tune, cmaes_tune, random_search
from tuning.space import GainSpace
from usvjax._xla import jit
from usvjax.metrics import AXES

__all__ = ["tune", "METHODS", "HELDOUT_SEED_OFFSET"]

METHODS = ("adam", "cmaes", "random", "compare")
#: Held-out scenarios come from seed + this offset: never the training samples.
HELDOUT_SEED_OFFSET = 10_000


def _within(history, target):
    """Rollouts spent until the running best first came within ``target``."""
    for best, n in zip(history.best_loss, history.rollouts, strict=True):
        if best <= target:
            return n
    return None


def tune(
    controller: str = "C4",
    *,
    scenario: Scenario | None = None,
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
) -> dict:
    """Tune ``controller``'s gains; write results to ``out`` (if given); return the summary."""
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if not (isinstance(batch, int) and batch > 0 and isinstance(heldout, int) and heldout > 0):
        raise ValueError("batch and heldout must be positive integers")
    adam_cfg = AdamConfig(iters=iters, lr=lr).validate()
    scenario = scenario or Scenario()
    space = GainSpace.create(controller, tuned=tuned, bounds=bounds)
    out = None if out is None else Path(out)
    if out is not None:
        try:
            out.mkdir(parents=True, exist_ok=True)
            (out / ".write_test").write_text("")
            (out / ".write_test").unlink()
        except OSError as err:
            raise ValueError(f"cannot write to output folder {str(out)!r}: {err}") from None
    t_start = time.perf_counter()
    train = draw_batch(scenario, seed, batch)
    test = draw_batch(scenario, seed + HELDOUT_SEED_OFFSET, heldout)
    loss_fn, info = make_loss(space, scenario, train, effort_weight=effort_weight, cvar=cvar)
    heldout_loss_fn, _ = make_loss(space, scenario, test, effort_weight=effort_weight, cvar=cvar)
    heldout_loss = jit(lambda th: heldout_loss_fn(th)[0])
    theta0 = space.initial()

    histories = {}
    if method in ("adam", "compare"):
        state = None if out is None else out / "adam_state.pkl"
        histories["adam"] = adam_tune(
            loss_fn, theta0, adam_cfg, batch, state_path=state, progress=progress
        )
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
            "train_loss_initial": h.loss[0] if name == "adam" else float(loss_fn(theta0)[0]),
            "train_loss_final": h.best_loss[-1],
            "heldout_loss_initial": float(heldout_loss(theta0)),
            "heldout_loss_final": float(heldout_loss(theta)),
            "heldout_before": before,
            "heldout_after": after,
            "miac_change_percent": [
                100 * (a / b - 1) for a, b in zip(after["miac"], before["miac"], strict=True)
            ],
            "effort_change_percent": [
                100 * (a / b - 1) for a, b in zip(after["effort"], before["effort"], strict=True)
            ],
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
        "scenario": {
            k: (v.to_dict() if hasattr(v, "to_dict") else v) for k, v in scenario.__dict__.items()
        },
        "tuned": space.labels(),
        "seed": seed,
        "loss_info": info,
        "results": results,
        "best_training_loss_found": best_overall,
        "wall_s_total": time.perf_counter() - t_start,
    }
    if out is not None:
        (out / "gains.json").write_text(
            json.dumps({space.controller.name: results[primary]["gains"]}, indent=2) + "\n"
        )
        (out / "history.json").write_text(
            json.dumps({k: h.to_dict() for k, h in histories.items()}, indent=2) + "\n"
        )
        (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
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
    fig.savefig(out / "loss_curves.png", dpi=110)
    plt.close(fig)


def print_table(summary: dict, file=sys.stdout) -> None:
    """Before/after on the held-out set, per method."""
    for name, r in summary["results"].items():
        b, a = r["heldout_before"], r["heldout_after"]
        print(
            f"\n{summary['controller']} tuned by {name}: {r['iterations']} iterations, "
            f"{r['rollouts']} rollouts, {r['wall_s']:.0f} s; held-out loss "
            f"{r['heldout_loss_initial']:.4g} -> {r['heldout_loss_final']:.4g}",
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
                f"| {ax} | {b['miac'][j]:.3e} | {a['miac'][j]:.3e} | "
                f"{r['miac_change_percent'][j]:+.1f} % | {b['effort'][j]:.4g} | "
                f"{a['effort'][j]:.4g} | {r['effort_change_percent'][j]:+.1f} % |",
                file=file,
            )
