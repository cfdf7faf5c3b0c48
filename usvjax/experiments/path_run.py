"""A path-following scenario run by ``usvjax run``: every guidance law of its
``[guidance]`` table through the one closed loop (:mod:`usvjax.guidance.path_following`),
its metrics per law (mean, max and final |cross-track error|, mean |tau|, divergence:
``metrics.json``, ``metrics.csv``) and the figures ``path.png`` (the tracks and the
waypoints) and ``cross_track.png``.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from usvjax.guidance.path_following import follow_path, path_of

__all__ = ["run_path_following", "path_entry", "path_grid", "path_csv", "path_figures"]


def path_entry(metrics) -> dict:
    """One guidance law's JSON entry (``null`` for NaN).

    Args:
        metrics: a :class:`~usvjax.guidance.path_following.PathMetrics` of one run.
    """

    def num(x):
        x = float(x)
        return x if math.isfinite(x) else None

    t_div = num(metrics.t_diverged)
    return {
        "mean_abs_cross_track": num(metrics.mean_abs_cross_track),
        "max_abs_cross_track": num(metrics.max_abs_cross_track),
        "final_abs_cross_track": num(metrics.final_abs_cross_track),
        "mean_abs_tau": [num(v) for v in np.asarray(metrics.mean_abs_tau)],
        "diverged": bool(metrics.diverged),
        "t_diverged": t_div,
    }


def path_grid(scenario, path) -> tuple[int, object]:
    """``(n_steps, mode)`` of a path-following scenario: its horizon (``t_final``, or the
    path's length at the guidance speed) in RK4 steps, a whole number of samples in
    sampled mode, and None or the :class:`~usvjax.simulation.modes.Sampled` mode.

    Args:
        scenario: a validated :class:`~usvjax.config.scenario.Scenario` with ``guidance``.
        path: its legs (:func:`~usvjax.guidance.path_following.path_of`).
    """
    from usvjax.simulation.modes import Sampled

    t_final = scenario.t_final or float(np.sum(np.asarray(path.length))) / scenario.guidance[
        0].speed  # fmt: skip
    mode = scenario.mode
    if not isinstance(mode, Sampled):
        return math.ceil(t_final / scenario.dt - 1e-9), None
    substeps = int(round(mode.ts / scenario.dt))
    samples = math.ceil(t_final / mode.ts - 1e-9)
    return samples * substeps, mode


def run_path_following(scenario, quiet: bool = False):
    """Every guidance law of ``scenario``: ``({kind: entry}, {kind: history})``.

    Args:
        scenario: a validated :class:`~usvjax.config.scenario.Scenario` with ``guidance``.
        quiet: no progress lines on stderr.
    """
    traj = scenario.source["trajectory"]
    path = path_of(traj["points"], closed=traj.get("closed", False))
    n_steps, mode = path_grid(scenario, path)
    entries, histories = {}, {}
    for i, spec in enumerate(scenario.guidance, 1):
        t0 = time.perf_counter()
        metrics, history = follow_path(
            scenario.plant, path, spec, dt=scenario.dt, n_steps=n_steps,
            current=scenario.current, ds_scale=scenario.dist.ds_scale, eta0=scenario.eta0,
            history=True, model=scenario.model, dist=scenario.dist, mode=mode,
        )  # fmt: skip
        entries[spec.kind], histories[spec.kind] = path_entry(metrics), history
        if not quiet:
            e = entries[spec.kind]
            status = (f"DIVERGED at t = {e['t_diverged']:.3f} s" if e["diverged"] else
                      f"mean |y_e| = {e['mean_abs_cross_track']:.4g} m, final "
                      f"{e['final_abs_cross_track']:.4g} m")  # fmt: skip
            print(f"[{i}/{len(scenario.guidance)}] {spec.kind.upper()}: {status}  "
                  f"({time.perf_counter() - t0:.1f} s)", file=sys.stderr)  # fmt: skip
    return entries, histories


def path_csv(entries: dict) -> str:
    """``metrics.csv`` of a path-following run, one row per guidance law.

    Args:
        entries: ``{kind: path_entry}``.
    """
    keys = ("mean_abs_cross_track", "max_abs_cross_track", "final_abs_cross_track")
    lines = ["guidance," + ",".join(keys) + ",tau_X,tau_Y,tau_N,diverged"]
    for kind, e in entries.items():
        cells = [e[k] for k in keys] + e["mean_abs_tau"]
        text = ",".join("" if v is None else repr(v) for v in cells)
        lines.append(f"{kind},{text},{str(e['diverged']).lower()}")
    return "\n".join(lines) + "\n"


def path_figures(scenario, histories: dict, folder: Path) -> list[Path]:
    """``path.png`` (the tracks, the legs, the waypoints) and ``cross_track.png``.

    Args:
        scenario: the scenario run.
        histories: ``{kind: (t, eta, cross, tau)}`` of :func:`run_path_following`.
        folder: where to write.
    """
    from usvjax.experiments.plots import path_following_figures

    points = scenario.source["trajectory"]["points"]
    return path_following_figures(histories, points, scenario.trajectory.name, folder)
