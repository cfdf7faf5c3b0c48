"""Does the network help? C4 against C3 on held-out vessels, per input map and condition.

``python -m tuning.rbf_study --out DIR [--small] [--json]``

For every trajectory and condition ("nominal": +-20 % plant variation and the paper's
d_m; "hard": +-40 % and d_m x 3), the gains are tuned on a training batch (the tuner's
default scenario: sampled control at Ts = 0.01 s, on the first ``tune_horizon`` seconds)
for C3 (K, Kv, xi, H) and, per RBF input map (:mod:`usvjax.controllers.rbf`), for C4's
gains (K, Kv, xi, H, delta) and for its gains and network (and centres, width). Every
variant, tuned or not, is then run on held-out vessels (another seed) over the whole
trajectory, in continuous and in sampled mode, and C4's MIAC is divided by C3's per vessel
and axis: the paper's gains against the paper's C3, tuned against tuned C3. C4 *beats* C3
on an axis where the mean ratio is below 1 by more than its spread over the held-out
vessels and by at least 1 % (``1 - mean > max(std, 0.01)``), and is *worse* where it is
above 1 likewise.

The folder records the study's configuration (``study_config.json``) and refuses another;
each tuning run keeps its own folder under ``tune/`` and resumes.
"""

from __future__ import annotations

import argparse
import functools
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import jax
import numpy as np

from tuning.loss import TuningSetup, batch_metrics, draw_batch
from tuning.run import HELDOUT_SEED_OFFSET, tune
from tuning.space import GainSpace
from usvjax.config.gains import resolve_gains
from usvjax.controllers.rbf import INPUT_MAPS
from usvjax.experiments.concurrent import run_concurrently
from usvjax.experiments.runfiles import check_manifest, dumps, prepare_output_folder, write_json
from usvjax.experiments.variation import VariationSpec
from usvjax.guidance.trajectories import get_trajectory
from usvjax.simulation.modes import (
    Continuous,
    Mode,
    Sampled,
    as_mode,
    check_grid,
    mode_record,
)
from usvjax.validation import dtype_name, integer, real
from usvjax.validation import seed as check_seed

__all__ = ["StudyConfig", "SMALL", "CONDITIONS", "run_study", "variants_of", "main"]

#: The conditions: plant variation and d_m scale (44)-(46).
CONDITIONS = {
    "nominal": VariationSpec(0.2),
    "hard": VariationSpec(0.4, dm_scale=3.0),
}
#: The smallest change of MIAC counted as an effect (a 0.1 % gain is no finding).
MIN_EFFECT = 0.01
C3_GAINS = ("K", "Kv", "xi", "H")
C4_GAINS = (*C3_GAINS, "delta")
C4_NETWORK = (*C4_GAINS, "centres", "width")


@dataclass(frozen=True)
class StudyConfig:
    """What the study runs (the defaults are the study of docs/results.md).

    Attributes:
        trajectories: "SET1", "SET2".
        conditions: keys of :data:`CONDITIONS`.
        modes: the evaluation modes, mode objects (one of each kind at most).
        maps: the RBF input maps.
        iters, batch: Adam iterations and training vessels per tuning run.
        heldout: held-out vessels per condition.
        seed: the training seed (held out: ``seed + HELDOUT_SEED_OFFSET``).
        tune_horizon: seconds of each trajectory the tuning runs see, per trajectory.
        eval_t_final: the evaluation horizon; None for the whole trajectory.
        dt: the RK4 step.
        tune_mode: the tuning runs' mode (sampled control at Ts = 0.01 s).
    """

    trajectories: tuple[str, ...] = ("SET1", "SET2")
    conditions: tuple[str, ...] = ("nominal", "hard")
    modes: tuple[Mode, ...] = (Continuous(), Sampled(0.01))
    maps: tuple[str, ...] = INPUT_MAPS
    iters: int = 16
    batch: int = 8
    heldout: int = 16
    seed: int = 0
    tune_horizon: tuple[float, ...] = (20.0, 30.0)
    eval_t_final: float | None = None
    dt: float = 2e-3
    tune_mode: Mode = Sampled(0.01)

    def validate(self) -> StudyConfig:
        """Check every field before any work; return it with the modes as mode objects."""
        for name, values, allowed in (
            ("trajectories", self.trajectories, ("SET1", "SET2")),
            ("conditions", self.conditions, tuple(CONDITIONS)),
            ("maps", self.maps, INPUT_MAPS),
        ):
            if not values or any(v not in allowed for v in values):
                raise ValueError(
                    f"{name} must be a non-empty subset of {list(allowed)}, got {values!r}"
                )
        integer(self.iters, "iters", minimum=1)
        integer(self.batch, "batch", minimum=1)
        integer(self.heldout, "heldout", minimum=1)
        check_seed(self.seed)
        if len(self.tune_horizon) != len(self.trajectories):
            raise ValueError(
                f"tune_horizon needs one value per trajectory, got {self.tune_horizon!r}"
            )
        for h in self.tune_horizon:
            real(h, "tune_horizon", positive=True)
        if self.eval_t_final is not None:
            real(self.eval_t_final, "eval_t_final", positive=True)
        real(self.dt, "dt", positive=True)
        if isinstance(self.modes, (str, Continuous, Sampled)) or not self.modes:
            raise ValueError(f"modes must be a non-empty tuple of modes, got {self.modes!r}")
        modes = tuple(as_mode(m) for m in self.modes)
        names = [m.name for m in modes]
        if len(set(names)) != len(names):  # a condition's rows are labelled by the name
            raise ValueError(f"modes holds two of one kind: {list(self.modes)!r}")
        tune_mode = as_mode(self.tune_mode)
        for traj, horizon in zip(self.trajectories, self.tune_horizon, strict=True):
            check_grid(self.dt, horizon, tune_mode)
            t_final = self.eval_t_final or get_trajectory(traj).t_final
            for mode in modes:
                check_grid(self.dt, t_final, mode, explicit_horizon=self.eval_t_final is not None)
        return replace(self, modes=modes, tune_mode=tune_mode)

    def to_dict(self) -> dict:
        """The fields as ``study_config.json`` records them: lists, each mode as
        :func:`~usvjax.simulation.modes.mode_record`'s keys."""
        record = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}
        record["modes"] = [mode_record(m) for m in self.modes]
        record["tune_mode"] = mode_record(self.tune_mode)
        return record


#: A few seconds of SET1, one map, three iterations: the notebook's and the tests' study.
SMALL = StudyConfig(
    trajectories=("SET1",), conditions=("nominal",), maps=("scaled",), iters=3,
    batch=2, heldout=4, tune_horizon=(3.0,), eval_t_final=5.0,
)  # fmt: skip


def variants_of(maps) -> list[tuple[str, str, str, tuple | None, str]]:
    """``(name, controller, input map, tuned gains or None, baseline name)`` per variant.

    Args:
        maps: the RBF input maps.
    """
    out = [("C3", "C3", "paper", None, "C3"), ("C3 tuned", "C3", "paper", C3_GAINS, "C3 tuned")]
    for m in maps:
        out += [
            (f"C4 {m}", "C4", m, None, "C3"),
            (f"C4 {m} tuned gains", "C4", m, C4_GAINS, "C3 tuned"),
            (f"C4 {m} tuned gains+network", "C4", m, C4_NETWORK, "C3 tuned"),
        ]
    return out


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _slug(*parts: str) -> str:
    return "_".join(p.replace(" ", "-").replace("+", "-") for p in parts)


def _run_dir(out, traj: str, cond: str, name: str):
    return None if out is None else out / "tune" / _slug(traj, cond, name)


def _log_ready(names: list[str], t0: float, i: int, _, seconds: float) -> None:
    _log(f"{names[i]} ({seconds:.0f} s; {time.perf_counter() - t0:.0f} s since the start)")


def _tuned_gains(cfg, run_dir, traj, horizon, cond, controller, input_map, tuned):
    """The variant's gains: its defaults (with the input map), tuned if ``tuned`` names any."""
    base = resolve_gains(controller, {"input_map": input_map} if controller == "C4" else None)
    if tuned is None:
        return base
    scenario = TuningSetup(trajectory=traj, mode=cfg.tune_mode, dt=cfg.dt,
                        t_final=horizon, variation=CONDITIONS[cond])  # fmt: skip
    summary = tune(
        controller, scenario=scenario, iters=cfg.iters, batch=cfg.batch, heldout=1,
        seed=cfg.seed, out=run_dir, tuned=tuned, base=base,
        progress=False, figures=False,
    )  # fmt: skip
    return resolve_gains(controller, summary["results"]["adam"]["gains"])


def _ratio_stats(c4, c3) -> dict:
    """Per-vessel C4/C3 MIAC ratios over the vessels where neither diverged."""
    ok = ~(c4["diverged"] | c3["diverged"])
    if not ok.any():
        return {"n": 0, "mean": [None] * 3, "std": [None] * 3, "min": [None] * 3,
                "max": [None] * 3, "beats": [False] * 3, "worse": [False] * 3}  # fmt: skip
    r = c4["miac"][ok] / c3["miac"][ok]
    mean, std = r.mean(axis=0), r.std(axis=0)
    return {
        "n": int(ok.sum()), "mean": mean.tolist(), "std": std.tolist(),
        "min": r.min(axis=0).tolist(), "max": r.max(axis=0).tolist(),
        "beats": (1 - mean > np.maximum(std, MIN_EFFECT)).tolist(),
        "worse": (mean - 1 > np.maximum(std, MIN_EFFECT)).tolist(),
    }  # fmt: skip


def run_study(cfg: StudyConfig = StudyConfig(), out=None) -> dict:
    """Tune, evaluate and compare (module docstring); write ``out`` if given.

    Args:
        cfg: what to run.
        out: the study folder (``study_config.json``, ``study.json``, ``tune/``,
            ``c4_over_c3.png``); None keeps tuning runs in memory only.

    Returns:
        ``{"config", "conditions": [{trajectory, condition, mode, variants, ratios}], ...}``.
    """
    cfg = cfg.validate()
    manifest = {"study": "rbf", **cfg.to_dict(), "dtype": dtype_name()}
    if out is not None:
        out = prepare_output_folder(out)
        if not check_manifest(out / "study_config.json", manifest, "study"):
            write_json(out / "study_config.json", manifest)
    t0 = time.perf_counter()
    variants = variants_of(cfg.maps)
    results = []
    for traj, horizon in zip(cfg.trajectories, cfg.tune_horizon, strict=True):
        for cond in cfg.conditions:
            # the variants' tuning runs are independent, and so are the modes'
            # evaluations: each on its own thread, so that two programs compile at once
            tuning = [functools.partial(_tuned_gains, cfg, _run_dir(out, traj, cond, name), traj,
                                        horizon, cond, controller, input_map, tuned)
                      for name, controller, input_map, tuned, _ in variants]  # fmt: skip
            names = [f"[{traj} {cond}] {v[0]}: gains ready" for v in variants]
            ran = run_concurrently(tuning, functools.partial(_log_ready, names, t0))
            gains = {v[0]: g for v, g in zip(variants, ran, strict=True)}
            evaluations = [functools.partial(_evaluate, cfg, traj, cond, mode, variants, gains)
                           for mode in cfg.modes]  # fmt: skip
            names = [f"[{traj} {cond} {mode.name}] evaluated" for mode in cfg.modes]
            results += run_concurrently(evaluations, functools.partial(_log_ready, names, t0))
    study = {"config": manifest, "conditions": results, "wall_s": time.perf_counter() - t0}
    if out is not None:
        write_json(out / "study.json", study)
        (out / "study.md").write_text(markdown_table(study))
        from tuning.rbf_study_plot import ratio_figure

        ratio_figure(study, out / "c4_over_c3.png")
    return study


def _evaluate(cfg, traj, cond, mode, variants, gains) -> dict:
    scenario = TuningSetup(
        trajectory=traj, mode=mode, dt=cfg.dt,
        t_final=cfg.eval_t_final, variation=CONDITIONS[cond],
    ).validate()  # fmt: skip
    batch = draw_batch(scenario, cfg.seed + HELDOUT_SEED_OFFSET, cfg.heldout)
    per = {}
    for name, controller, _, _, _ in variants:
        space = GainSpace.create(controller, tuned=("K",), base=gains[name])
        m = batch_metrics(space, scenario, batch, space.initial())
        diverged = np.asarray(m.diverged)
        per[name] = {"miac": np.asarray(m.miac, dtype=float), "diverged": diverged}
    summary = {}
    for name, _, _, _, _ in variants:
        miac, div = per[name]["miac"], per[name]["diverged"]
        summary[name] = {
            "miac_mean": miac[~div].mean(axis=0).tolist() if (~div).any() else [None] * 3,
            "n_diverged": int(div.sum()),
            "miac_per_vessel": [
                None if d else row for row, d in zip(miac.tolist(), div, strict=True)
            ],
        }
    ratios = {name: {"baseline": base, **_ratio_stats(per[name], per[base])}
              for name, controller, _, _, base in variants if controller == "C4"}  # fmt: skip
    return {"trajectory": traj, "condition": cond, "mode": mode.name, "variants": summary,
            "ratios": ratios}  # fmt: skip


def markdown_table(study: dict) -> str:
    """C4/C3 per condition and axis, mean +- std over the held-out vessels (``*`` beats,
    ``!`` worse)."""
    lines = ["| condition | variant | C4/C3 x | C4/C3 y | C4/C3 psi |", "|---|---|---|---|---|"]
    for c in study["conditions"]:
        label = f"{c['trajectory']} {c['condition']} {c['mode']}"
        for name, r in c["ratios"].items():
            cells = []
            for a in range(3):
                if r["mean"][a] is None:
                    cells.append("diverged")
                    continue
                mark = "*" if r["beats"][a] else ("!" if r["worse"][a] else "")
                cells.append(f"{r['mean'][a]:.3f} +- {r['std'][a]:.3f}{mark}")
            lines.append(f"| {label} | {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m tuning.rbf_study --out DIR [--small] [--json]``; exit 2 on a bad argument.

    Args:
        argv: the command line; None for ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(
        prog="python -m tuning.rbf_study", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", required=True, help="the study folder (resumable)")
    parser.add_argument(
        "--small", action="store_true", help="the small study (SMALL), about 2 minutes"
    )
    parser.add_argument("--iters", type=int, default=None, help="Adam iterations per tuning")
    parser.add_argument("--heldout", type=int, default=None, help="held-out vessels")
    parser.add_argument("--json", action="store_true", help="print study.json to stdout")
    args = parser.parse_args(argv)
    # C4/C3 ratios of ~1e-4 m errors: float64, as usvjax's CLI runs
    jax.config.update("jax_enable_x64", True)
    cfg = SMALL if args.small else StudyConfig()
    if args.iters is not None:
        cfg = replace(cfg, iters=args.iters)
    if args.heldout is not None:
        cfg = replace(cfg, heldout=args.heldout)
    try:
        cfg.validate()
        study = run_study(cfg, Path(args.out))
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    print(dumps(study) if args.json else markdown_table(study), end="" if not args.json else "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
