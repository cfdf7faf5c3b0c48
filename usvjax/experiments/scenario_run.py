"""``usvjax run SCENARIO.toml``: every controller of a scenario file, its metrics and figures.

Writes to the output folder ``metrics.json`` (per controller: MIAC (48), mean |tau|,
max |e| per axis, divergence), ``metrics.csv`` (the same, one row per controller and
axis), ``scenario.json`` (the scenario as read, the dtype and the usvjax version) and
the figures: the track in the plane with the reference (and the waypoints), the errors,
the control forces and the controllers' estimates against the true disturbances.
"""

from __future__ import annotations

import math
import sys
import warnings
from pathlib import Path

import numpy as np

from usvjax._version import __version__
from usvjax.config.gains import resolve_gains
from usvjax.config.scenario import Scenario
from usvjax.experiments.concurrent import eigenvalues_concurrently, run_concurrently
from usvjax.experiments.runfiles import atomic_write, prepare_output_folder, write_json
from usvjax.simulation.metrics import AXES, status_line
from usvjax.simulation.simulate import simulate
from usvjax.simulation.stability import check_step_size
from usvjax.validation import dtype_name

__all__ = ["run_scenario", "metrics_entry"]


def metrics_entry(metrics, history=None) -> dict:
    """One controller's JSON entry: miac, mean_abs_tau, max_abs_e, diverged, t_diverged,
    and with the history max_abs_tau_delivered and saturated_fraction.

    Args:
        metrics: a rollout's :class:`~usvjax.simulation.metrics.Metrics` (one rollout, no batch).
        history: its :data:`~usvjax.simulation.closed_loop.History`, or None (no actuator figures).
    """
    t_div = float(metrics.t_diverged)
    entry = {
        "miac": np.asarray(metrics.miac, dtype=float).tolist(),
        "mean_abs_tau": np.asarray(metrics.mean_abs_tau, dtype=float).tolist(),
        "max_abs_e": np.asarray(metrics.max_abs_e, dtype=float).tolist(),
        "diverged": bool(metrics.diverged),
        "t_diverged": t_div if math.isfinite(t_div) else None,
    }
    if history is not None:
        delivered = np.asarray(history.tau_delivered)
        # a NaN of a diverged run does not count
        entry["max_abs_tau_delivered"] = np.nanmax(np.abs(delivered), axis=0).tolist()
        # the rollout's own count (ClosedLoop.saturated), the number a sweep reports
        entry["saturated_fraction"] = np.asarray(metrics.saturated_fraction, float).tolist()
    return entry


def _csv(entries: dict) -> str:
    keys = ("miac", "mean_abs_tau", "max_abs_e", "max_abs_tau_delivered", "saturated_fraction")
    lines = ["controller,axis," + ",".join(keys) + ",diverged"]
    for name, e in entries.items():
        for j, a in enumerate(AXES):
            cells = [e[k][j] for k in keys]
            text = ",".join("" if not math.isfinite(v) else repr(v) for v in cells)
            lines.append(f"{name},{a},{text},{str(e['diverged']).lower()}")
    return "\n".join(lines) + "\n"


def run_scenario(
    scenario: Scenario, out: str | Path | None = None, figures: bool = True, quiet: bool = False
) -> dict:
    """Simulate every controller of ``scenario``; write the results to ``out`` (if given).

    Args:
        scenario: a validated :class:`~usvjax.config.scenario.Scenario`.
        out: the output folder (created; None writes nothing).
        figures: write the figures too.
        quiet: no progress lines on stderr.

    Returns:
        ``{controller: metrics_entry}``.
    """
    if scenario.guidance is not None:
        return _follow(scenario, out, figures, quiet)
    if scenario.replay is not None:
        from usvjax.experiments.replay_run import run_replay

        return run_replay(scenario, out, figures, quiet)
    # every controller's RK4 step size is checked before anything is written or compiled
    gains = {name: resolve_gains(name, scenario.gains.get(name)) for name in scenario.controllers}
    eigenvalues_concurrently([(name, scenario.trajectory, gains[name])
                              for name in scenario.controllers], scenario.model)  # fmt: skip
    caught = {}
    for name in scenario.controllers:
        with warnings.catch_warnings(record=True) as caught[name]:
            warnings.simplefilter("always")  # reported with the runs' lines below
            check_step_size(name, scenario.trajectory, gains[name], scenario.model, scenario.dt,
                            scenario.mode)  # fmt: skip
    folder = None if out is None else prepare_output_folder(out)
    names = scenario.controllers

    def call(name):
        return lambda: simulate(
            name, scenario.trajectory, gains=gains[name], plant=scenario.plant,
            model=scenario.model, dist=scenario.dist, eta0=scenario.eta0,
            eta_dot0=scenario.eta_dot0, dt=scenario.dt, t_final=scenario.t_final,
            mode=scenario.mode,
            history=True,  # the same program as `usvjax reproduce`: equal numbers
            check_dt=False,  # checked above
        )  # fmt: skip

    def done(i, res, seconds):
        if not quiet:
            for w in caught[names[i]]:
                print(f"      warning ({names[i]}): {w.message}", file=sys.stderr)
            e = metrics_entry(res.metrics, res.history)
            status = status_line(e["diverged"], e["t_diverged"], e["miac"])
            print(f"[{i + 1}/{len(names)}] {names[i]}: {status}  ({seconds:.1f} s)",
                  file=sys.stderr)  # fmt: skip
        if folder is not None and figures:  # while the other controllers' rollouts run
            _controller_figures(scenario, names[i], res, folder)

    ran = run_concurrently([call(name) for name in names], done)
    results = dict(zip(names, ran, strict=True))
    entries = {name: metrics_entry(res.metrics, res.history) for name, res in results.items()}
    if folder is not None:
        _write(scenario, folder, entries, _csv(entries))
        if figures:
            _tracking_figure(scenario, results, folder)
    return entries


def _write(scenario: Scenario, folder: Path, entries: dict, csv_text: str) -> None:
    """metrics.json, metrics.csv and scenario.json (the file as read, dtype, version)."""
    write_json(folder / "metrics.json", entries)
    atomic_write(folder / "metrics.csv", csv_text)
    write_json(
        folder / "scenario.json",
        {"scenario": scenario.source, "dtype": dtype_name(), "usvjax_version": __version__},
    )


def _follow(scenario: Scenario, out, figures: bool, quiet: bool) -> dict:
    from usvjax.experiments.path_run import path_csv, path_figures, run_path_following

    folder = None if out is None else prepare_output_folder(out)
    entries, histories = run_path_following(scenario, quiet=quiet)
    if folder is not None:
        _write(scenario, folder, entries, path_csv(entries))
        if figures:
            path_figures(scenario, histories, folder)
    return entries


def _tracking_figure(scenario: Scenario, results: dict, folder: Path) -> Path:
    """Every controller's track and errors (``tracking.png``), the waypoints marked."""
    from usvjax.experiments import plots

    points = scenario.source.get("trajectory", {}).get("points")
    return plots.tracking_figure(results, scenario.trajectory.name, folder / "tracking.png",
                                 points)  # fmt: skip


def _controller_figures(scenario: Scenario, c: str, res, folder: Path) -> list[Path]:
    """One controller's control input (``control_<c>.png``) and each estimate it keeps
    (``estimate_<c>_<estimate>.png``)."""
    from usvjax.experiments import plots

    name = scenario.trajectory.name
    paths = [plots.control_figure(res, c, name, folder / f"control_{c}.png")]
    estimates = res.history.estimates if isinstance(res.history.estimates, dict) else {}
    for est in estimates:
        paths.append(plots.estimate_figure(res, c, name, folder / f"estimate_{c}_{est}.png", est))
    return paths
