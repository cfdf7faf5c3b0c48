"""Reproduce the paper's section V: SET1/SET2 for every controller, Tables 2 and 3, Figs 4-11.

The paper's printed values (docs/design.md section 8) always stand beside ours. Table 3 has
no numbers in the paper's text, only C4 as a percentage of the other controllers, so
that is what Table 3 compares.
"""

from __future__ import annotations

import csv
import io
import sys
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from usvjax.clock import since_process_start
from usvjax.config.gains import check_gains_run, resolve_gains, validate_gain_overrides
from usvjax.controllers import get_controller, paper_controllers
from usvjax.experiments.concurrent import eigenvalues_concurrently, run_concurrently
from usvjax.experiments.runfiles import atomic_write, prepare_output_folder, write_json
from usvjax.guidance.trajectories import get_trajectory
from usvjax.simulation.metrics import AXES, format_value, status_line
from usvjax.simulation.modes import Continuous, Mode, Sampled, as_mode, check_grid, record_with_mode
from usvjax.simulation.simulate import simulate
from usvjax.simulation.stability import check_step_size
from usvjax.validation import dtype_name, float32_allowed
from usvjax.vessels.hull import PRESETS, make_vessel

__all__ = ["PAPER_TABLE2", "PAPER_TABLE3_PERCENT", "ReproduceConfig", "reproduce"]

#: The paper's two experiments.
PAPER_TRAJECTORIES = ("SET1", "SET2")

#: Table 2 (SET1) as printed: MIAC of x_e, y_e, psi_e.
PAPER_TABLE2 = {
    "C1": (0.0190, 0.0226, 0.0152),
    "C2": (0.0246, 0.0275, 0.0364),
    "C3": (0.0022, 0.0018, 0.0015),
    "C4": (0.0018, 0.0014, 0.0011),
}
#: Table 3 (SET2) in the text: C4's MIAC as a percentage of each other controller's.
PAPER_TABLE3_PERCENT = {
    "C1": (0.013, 0.022, 0.48),
    "C2": (0.082, 0.318, 0.49),
    "C3": (10.0, 41.3, 15.1),
}


@dataclass
class ReproduceConfig:
    out: str = "results"
    dt: float = 1e-3
    preset: str = "cybership2"
    mode: Mode = Continuous()  # or Sampled(ts)
    t_final: float | None = None  # truncate every trajectory (smoke tests)
    figures: bool = True
    #: default: the registered controllers with a row in the paper's tables
    controllers: tuple[str, ...] = field(default_factory=paper_controllers)
    gains: dict | None = None  # per-controller overrides, {"C4": {"Kv": 50.0}}

    def validate(self) -> ReproduceConfig:
        """Check every field and every run's RK4 step size before anything is written."""
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; choose one of {sorted(PRESETS)}")
        if isinstance(self.controllers, str) or not self.controllers:
            raise ValueError(f"controllers must be a non-empty list, got {self.controllers!r}")
        controllers = tuple(get_controller(c).name for c in self.controllers)
        if len(set(controllers)) != len(controllers):
            raise ValueError(f"controllers name one twice: {list(self.controllers)}")
        gains = validate_gain_overrides(self.gains or {})
        check_gains_run(gains, controllers, "gains")
        model = make_vessel(self.preset)
        mode = as_mode(self.mode)
        trajectories = [get_trajectory(tr) for tr in PAPER_TRAJECTORIES]
        for tr in trajectories:
            t_final = tr.t_final if self.t_final is None else self.t_final
            check_grid(self.dt, t_final, mode, explicit_horizon=self.t_final is not None)
        for c in controllers:
            float32_allowed(get_controller(c))
        own = {c: resolve_gains(c, gains.get(c)) for c in controllers}
        cases = [(c, tr, own[c]) for tr in trajectories for c in controllers]
        eigenvalues_concurrently(cases, model)
        for c, tr, g in cases:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")  # run_all reports the chatter warnings
                check_step_size(c, tr, g, model, self.dt, mode)
        return replace(self, mode=mode, controllers=controllers, gains=gains or None)

    def to_dict(self) -> dict:
        """The fields as a run's record (``config.json``) gives them, the mode as
        :func:`~usvjax.simulation.modes.mode_record`'s keys."""
        return record_with_mode(self)


def _progress(msg: str, quiet: bool = False) -> None:
    if not quiet:
        print(msg, file=sys.stderr, flush=True)


def run_all(cfg: ReproduceConfig, quiet: bool = False, on_trajectory=None):
    """Simulate every (trajectory, controller); return results with histories.

    The runs are independent programs, run concurrently (:mod:`usvjax.experiments.concurrent`),
    each line printed when its result is ready. The step-size check and its warnings
    come first, in order, on this thread (``warnings`` is global state, not a thing
    for threads to share).

    Args:
        cfg: the validated experiment.
        quiet: no progress lines on stderr.
        on_trajectory: called on this thread as ``on_trajectory(trajectory, per_ctrl)``
            (``per_ctrl`` in ``cfg.controllers``' order) as soon as a trajectory's runs are
            all done, while the other trajectory's still run; None for no call.
    """
    plant = make_vessel(cfg.preset)
    runs = [(tr, c) for tr in PAPER_TRAJECTORIES for c in cfg.controllers]
    gains = {c: resolve_gains(c, (cfg.gains or {}).get(c)) for c in cfg.controllers}
    for tr_name, c_name in runs:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_step_size(c_name, get_trajectory(tr_name), gains[c_name], plant, cfg.dt,
                            cfg.mode)  # fmt: skip
        for w in caught:
            _progress(f"      warning ({tr_name} {c_name}): {w.message}", quiet)

    def call(tr_name, c_name):
        return lambda: simulate(
            c_name, tr_name, gains=gains[c_name], plant=plant, model=plant, dt=cfg.dt,
            t_final=cfg.t_final, mode=cfg.mode, history=True,
            check_dt=False,  # checked above
        )  # fmt: skip

    ready: dict[str, dict[str, object]] = {tr: {} for tr in PAPER_TRAJECTORIES}

    def done(i, res, seconds):
        m = res.metrics
        status = status_line(bool(m.diverged), float(m.t_diverged), np.asarray(m.miac))
        tr_name, c_name = runs[i]
        _progress(f"[{i + 1}/{len(runs)}] {tr_name} {c_name}: {status}  ({seconds:.1f} s)",
                  quiet)  # fmt: skip
        ready[tr_name][c_name] = res
        if on_trajectory is not None and len(ready[tr_name]) == len(cfg.controllers):
            on_trajectory(tr_name, {c: ready[tr_name][c] for c in cfg.controllers})

    run_concurrently([call(*run) for run in runs], done)
    return {tr: {c: ready[tr][c] for c in cfg.controllers} for tr in PAPER_TRAJECTORIES}


def miac_table(results) -> dict:
    """The miac.json payload: {"SET1": {"C2": {"x":..,"y":..,"psi":..}, ...}, ...}.

    A diverged rollout has null values and its divergence time under "diverged_at".
    """
    table: dict = {}
    for tr, per_ctrl in results.items():
        table[tr] = {}
        for c, res in per_ctrl.items():
            m = res.metrics
            if bool(m.diverged):
                entry = {a: None for a in AXES} | {"diverged_at": float(m.t_diverged)}
            else:
                entry = {a: float(v) for a, v in zip(AXES, np.asarray(m.miac), strict=True)}
            table[tr][c] = entry
    return table


def _table_controllers(per_ctrl: dict) -> list[str]:
    """The paper's rows (run or not), then every other controller that ran, in run order."""
    paper = list(paper_controllers())
    return paper + [c for c in per_ctrl if c not in paper]


def _paper_value(table: dict, c: str, j: int):
    row = get_controller(c).paper_row
    return table[row][j] if row in table else None


def _table2_rows(miac: dict):
    rows = []
    for c in _table_controllers(miac["SET1"]):
        ours = miac["SET1"].get(c)
        for j, a in enumerate(AXES):
            paper = _paper_value(PAPER_TABLE2, c, j)
            if ours is None:
                rows.append((c, a, "not run", paper, ""))
            elif ours[a] is None:
                rows.append((c, a, f"diverged at t={ours['diverged_at']:.2f}", paper, ""))
            else:
                rows.append((c, a, ours[a], paper, "" if paper is None else ours[a] / paper))
    return rows


def _table3_rows(miac: dict):
    """SET2: our MIAC, and C4 as a percentage of each controller, ours beside the paper's."""
    rows = []
    c4 = miac["SET2"].get("C4")
    for c in _table_controllers(miac["SET2"]):
        ours = miac["SET2"].get(c)
        for j, a in enumerate(AXES):
            paper_pct = _paper_value(PAPER_TABLE3_PERCENT, c, j)
            if ours is None:
                rows.append((c, a, "not run", "", paper_pct))
                continue
            if ours[a] is None:
                rows.append((c, a, f"diverged at t={ours['diverged_at']:.2f}", "", paper_pct))
                continue
            pct = ""
            if c != "C4" and c4 is not None and c4[a] is not None:
                pct = 100.0 * c4[a] / ours[a]
            rows.append((c, a, ours[a], pct, paper_pct))
    return rows


def _cell(v) -> str:
    if isinstance(v, float):
        return format_value(v)
    return "" if v is None else str(v)


def _write_table(path_stem: Path, header, rows, title: str, notes: list[str]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(header)
    for r in rows:
        w.writerow(["" if v is None else v for v in r])
    atomic_write(path_stem.with_suffix(".csv"), buf.getvalue())
    lines = [f"## {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(v) for v in r) + " |" for r in rows]
    lines += [""] + notes
    text = "\n".join(lines) + "\n"
    atomic_write(path_stem.with_suffix(".md"), text)
    return text


def write_tables(miac: dict, out: Path, cfg: ReproduceConfig) -> str:
    setup = (
        f"Setup: preset `{cfg.preset}`, dt = {cfg.dt:g} s, mode `{cfg.mode.name}`"
        + (f", Ts = {cfg.mode.ts:g} s" if isinstance(cfg.mode, Sampled) else "")
        + (f", horizon truncated to {cfg.t_final:g} s" if cfg.t_final else "")
        + ("" if dtype_name() == "float64" else f", {dtype_name()}")
        + "; RBFNN n = 5, c_j = (-1 + 0.5 (j-1)) * ones(12), b = 10, W_hat(0) = 0; "
        "observer Z(0) = -H^-1 eta_dot(0); C1 is our documented reconstruction "
        "(usvjax/controllers/linear.py), linearised at u0 = 3, psi0 = psi_d(0), "
        "virtual-command limit v_max = (6, 6, 1)."
    )
    t2 = _write_table(
        out / "table2",
        ["controller", "axis", "MIAC (ours)", "MIAC (paper)", "ours / paper"],
        _table2_rows(miac),
        "Table 2: MIAC on SET1, ours beside the paper's",
        [setup],
    )
    t3 = _write_table(
        out / "table3",
        ["controller", "axis", "MIAC (ours)", "C4 as % of this (ours)", "C4 as % (paper)"],
        _table3_rows(miac),
        "Table 3: MIAC on SET2 (the paper prints only C4 as % of others)",
        [setup],
    )
    return t2 + "\n" + t3


def reproduce(cfg: ReproduceConfig, quiet: bool = False, print_tables: bool = True) -> dict:
    """Run the experiment, write miac.json, tables and figures to ``cfg.out``; return miac.

    Args:
        cfg: the experiment (validated here, before ``cfg.out`` is created).
        quiet: no progress lines on stderr.
        print_tables: print Tables 2/3 (markdown) on stdout.
    """
    cfg = cfg.validate()
    out = prepare_output_folder(cfg.out)
    t0 = time.perf_counter()

    def draw(trajectory, per_ctrl):
        # on this thread, while the other trajectory's rollouts run on the pool's
        from usvjax.experiments import plots

        paths = plots.trajectory_figures(trajectory, per_ctrl, out)
        _progress(f"wrote {len(paths)} figures of {trajectory} to {out}", quiet)

    results = run_all(cfg, quiet, on_trajectory=draw if cfg.figures else None)
    miac = miac_table(results)
    write_json(out / "miac.json", miac)
    tables = write_tables(miac, out, cfg)
    wall = time.perf_counter() - t0
    meta = cfg.to_dict() | {"dtype": dtype_name(), "wall_time_s": wall}
    write_json(out / "config.json", meta)
    if print_tables:
        print(tables)
    _progress(f"done in {since_process_start():.1f} s since start ({wall:.1f} s running); "
              f"results in {out}/", quiet)  # fmt: skip
    return miac
