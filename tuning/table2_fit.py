"""Fitting the paper's unstated settings to its printed Table 2 (SET1).

``python -m tuning.table2_fit --out DIR [--small] [--json]`` (resumable: each finished
combination is kept in DIR)

The loss is the mean square of ``log(ours / printed)`` over the 12 printed SET1 entries
(C1-C4, x, y, psi; :data:`usvjax.experiments.reproduce.PAPER_TABLE2`). The candidate
unknowns, none of which the paper prints:

- continuous, fitted by Levenberg-Marquardt on their logarithms with the Jacobian from
  forward-mode AD (:data:`CONTINUOUS`): the boundary layer Delta of sat (23) (C3, C4), the
  RBF width b (26) and adaptation constant delta (30) (C4), and a measurement-noise level
  on the pose and on the velocity (every controller, :mod:`usvjax.elements.sensors`);
- discrete, every combination enumerated (:data:`DISCRETE`): the preset (the 2004
  CyberShip II coefficients or the paper's Table 1), the sampling (continuous control,
  or zero-order-hold control at Ts = 0.01 s or 0.05 s) and the observer's start
  (``d_s_hat(0) = 0``, ours, or ``Z(0) = 0``, which starts the estimate at
  ``H^-1 eta_dot(0)``).

Identifiability at the best fit: the Jacobian J of the 12 log-ratios with respect to the
log-parameters; a parameter is identifiable where its column is large and not a
combination of the others. Reported: the singular values of J, each parameter's
sensitivity ``||J[:, k]||`` and its standard error ``sqrt(diag((J^T J)^-1)) * rms``
(in log units: 1 is a factor e). An unknown nothing depends on has a zero column.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from usvjax import disturbance, jit
from usvjax.controllers import get_controller
from usvjax.controllers.smc import SMCState
from usvjax.elements.sensors import SensorNoise
from usvjax.experiments.reproduce import PAPER_TABLE2
from usvjax.experiments.runfiles import (
    check_manifest,
    config_differences,
    dumps,
    prepare_output_folder,
    write_json,
)
from usvjax.guidance.trajectories import get_trajectory
from usvjax.simulation.rollout import make_rollout
from usvjax.simulation.simulate import initial_state
from usvjax.validation import dtype_name, integer, real
from usvjax.vessels.hull import make_vessel

__all__ = ["CONTINUOUS", "DISCRETE", "FitConfig", "SMALL", "fit_table2", "main"]

CONTROLLERS = ("C1", "C2", "C3", "C4")
#: name: (initial value, lower bound, upper bound), fitted as log.
CONTINUOUS = {
    "Delta": (0.1, 1e-4, 10.0),
    "width": (10.0, 0.1, 1e3),
    "delta": (0.1, 1e-3, 1e2),
    "sigma_eta": (1e-4, 1e-7, 0.1),
    "sigma_eta_dot": (1e-4, 1e-7, 1.0),
}
DISCRETE = {
    "preset": ("cybership2", "paper_table1"),
    "sampling": (None, 0.01, 0.05),
    "observer_start": ("estimate_zero", "Z_zero"),
}


@dataclass(frozen=True)
class FitConfig:
    """What the fit runs.

    Attributes:
        dt: the RK4 step [s].
        t_final: the horizon; None for SET1's 40 s.
        iters: Levenberg-Marquardt iterations per discrete combination.
        presets, samplings, observer_starts: the discrete candidates enumerated.
        noise_seed: the sensor noise's seed.
    """

    dt: float = 2e-3
    t_final: float | None = None
    iters: int = 8
    presets: tuple = DISCRETE["preset"]
    samplings: tuple = DISCRETE["sampling"]
    observer_starts: tuple = DISCRETE["observer_start"]
    noise_seed: int = 0

    def validate(self) -> FitConfig:
        real(self.dt, "dt", positive=True)
        if self.t_final is not None:
            real(self.t_final, "t_final", positive=True)
        integer(self.iters, "iters", minimum=1)
        for name, values, allowed in (
            ("presets", self.presets, DISCRETE["preset"]),
            ("samplings", self.samplings, DISCRETE["sampling"]),
            ("observer_starts", self.observer_starts, DISCRETE["observer_start"]),
        ):
            if not values or any(v not in allowed for v in values):
                raise ValueError(
                    f"{name} must be a non-empty subset of {list(allowed)}, got {values!r}"
                )
        return self


#: Two seconds, continuous control, both presets, two iterations (tests, notebook).
SMALL = FitConfig(t_final=2.0, iters=2, presets=("cybership2", "paper_table1"),
                  samplings=(None,), observer_starts=("estimate_zero",))  # fmt: skip


def _z_zero_init(controller):
    """The controller with the observer started at Z(0) = 0 instead of d_s_hat(0) = 0."""

    def init(gains, model, ref0, eta0, eta_dot0):
        state = controller.init(gains, model, ref0, eta0, eta_dot0)
        return SMCState(state.Z.map(jnp.zeros_like), state.W_hat)

    return controller.replace(name=f"{controller.name}/Z0", init=init)


def _log_miac_fn(cfg: FitConfig, sampling, observer_start):
    """``f(log_params, plant) -> (12,)`` log MIAC of C1-C4 on SET1, row by row (the
    vessel an argument, so both presets share one compiled program)."""
    traj = get_trajectory("SET1")
    mode = "continuous" if sampling is None else "sampled"
    controllers = [get_controller(c) for c in CONTROLLERS]
    if observer_start == "Z_zero":
        controllers = [c if c.name in ("C1", "C2") else _z_zero_init(c) for c in controllers]
    # no fusion boundaries: a forward-mode Jacobian of a single rollout is not the wide
    # batch they pay in, and with them the program took twice as long to compile
    rollouts = [
        make_rollout(c, traj, dt=cfg.dt, t_final=cfg.t_final, mode=mode, ts=sampling,
                     fusion_boundaries=False)
        for c in controllers
    ]  # fmt: skip
    eta0, eta_dot0 = initial_state(traj)
    defaults = [c.default_gains() for c in controllers]
    key = jax.random.PRNGKey(cfg.noise_seed)
    names = list(CONTINUOUS)

    def f(log_params, plant):
        p = dict(zip(names, jnp.exp(log_params), strict=True))
        noise = SensorNoise(key, p["sigma_eta"] * jnp.ones(3), p["sigma_eta_dot"] * jnp.ones(3))
        dist = disturbance()._replace(noise=noise)
        rows = []
        for c, g, run in zip(controllers, defaults, rollouts, strict=True):
            if c.name.startswith("C3"):
                g = g._replace(Delta=p["Delta"])
            elif c.name.startswith("C4"):
                g = g._replace(Delta=p["Delta"], width=p["width"], delta=p["delta"])
            rows.append(jnp.log(run(g, plant, plant, dist, eta0, eta_dot0).miac))
        return jnp.concatenate(rows)

    return f


def _levenberg_marquardt(value_and_jac, x0, lo, hi, target, iters):
    """Minimise ``mean((f(x) - target)^2)`` inside the box [lo, hi] (log units).

    Returns ``(x, r, J)``, ``r = f(x) - target`` and ``J`` at the last accepted ``x``."""
    x = x0
    y, J = value_and_jac(x)
    r = y - target
    if not np.all(np.isfinite(r)) or not np.all(np.isfinite(J)):
        return x, r, J
    lam = 1e-2
    for _ in range(iters):
        A = J.T @ J
        g = J.T @ r
        while lam < 1e8:
            step = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), -g)
            x_new = np.clip(x + step, lo, hi)
            y_new, J_new = value_and_jac(x_new)
            r_new = y_new - target
            ok = np.all(np.isfinite(r_new)) and np.all(np.isfinite(J_new))
            if ok and r_new @ r_new < r @ r:
                x, r, J, lam = x_new, r_new, J_new, lam / 3
                break
            lam *= 10
        else:
            break
    return x, r, J


def fit_table2(cfg: FitConfig = FitConfig(), progress: bool = True, out=None) -> dict:
    """Fit the continuous unknowns for every discrete combination (module docstring).

    Args:
        cfg: what to run.
        progress: a line per combination on stderr.
        out: None, or a folder keeping each finished combination
            (``candidates/*.json``, under ``fit_config.json``): a rerun with the same
            configuration takes them instead of fitting again; another is refused.

    Returns:
        ``{"best": {...}, "candidates": [...], "config": ...}``; each candidate holds its
        discrete choice, the fitted parameters, the loss, the residual per entry and the
        identifiability of each parameter.
    """
    cfg = cfg.validate()
    target = np.log(np.array([PAPER_TABLE2[c] for c in CONTROLLERS], dtype=float).ravel())
    names = list(CONTINUOUS)
    x0 = np.log([CONTINUOUS[n][0] for n in names])
    lo = np.log([CONTINUOUS[n][1] for n in names])
    hi = np.log([CONTINUOUS[n][2] for n in names])
    t0 = time.perf_counter()
    config = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}
    config["dtype"] = dtype_name()  # a cached candidate of another dtype is not adopted
    done = None if out is None else _candidate_folder(out, config)
    candidates = []
    combos = list(itertools.product(cfg.samplings, cfg.observer_starts, cfg.presets))
    programs = {}
    for k, (sampling, start, preset) in enumerate(combos):
        kept = None if done is None else done / f"{preset}_{sampling or 'continuous'}_{start}.json"
        adopted = None if kept is None else adopted_candidate(kept, config)
        if adopted is not None:
            candidates.append(adopted)
            continue
        if (sampling, start) not in programs:
            f = _log_miac_fn(cfg, sampling, start)

            # one program gives the value and the Jacobian (forward mode: one tangent per
            # parameter, the value is the primal of the same pass)
            def both(x, v, f=f):
                y = f(x, v)
                return y, y

            programs[sampling, start] = jit(jax.jacfwd(both, has_aux=True))
        program, plant = programs[sampling, start], make_vessel(preset)

        def value_and_jac(x, program=program, plant=plant):
            J, y = program(jnp.asarray(x), plant)
            return np.asarray(y, dtype=float), np.asarray(J, dtype=float)

        y0, _ = value_and_jac(x0)
        x, r, J = _levenberg_marquardt(value_and_jac, x0, lo, hi, target, cfg.iters)
        candidates.append(_candidate(preset, sampling, start, names, x, r, y0 - target, J, lo, hi))
        if kept is not None:  # with its configuration: nothing is adopted by name alone
            write_json(kept, {"config": config, "candidate": candidates[-1]})
        if progress:
            loss = candidates[-1]["loss"]
            print(f"[{k + 1}/{len(combos)}] {preset} {sampling or 'continuous'} {start}: "
                  f"{'diverged' if loss is None else f'loss {loss:.3f}'} "
                  f"({time.perf_counter() - t0:.0f} s)", file=sys.stderr, flush=True)  # fmt: skip
    finite = [c for c in candidates if c["loss"] is not None]
    best = min(finite, key=lambda c: c["loss"]) if finite else None
    return {"best": best, "candidates": candidates, "config": config,
            "wall_s": time.perf_counter() - t0}  # fmt: skip


def adopted_candidate(path: Path, config: dict) -> dict | None:
    """The candidate kept at ``path`` if it was computed under ``config``, else None (it
    is then computed again and the file replaced): a file of another fit, of another
    dtype, unreadable or without its configuration is never adopted.

    Args:
        path: a ``candidates/*.json`` file (it may not exist).
        config: this fit's configuration.
    """
    try:
        held = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(held, dict) or set(held) != {"config", "candidate"}:
        return None
    if config_differences(held["config"], json.loads(dumps(config))) or not isinstance(
        held["candidate"], dict
    ):
        return None
    return held["candidate"]


def _candidate_folder(out, config: dict):
    out = prepare_output_folder(out)
    if not check_manifest(out / "fit_config.json", config, "Table 2 fit"):
        write_json(out / "fit_config.json", config)
    (out / "candidates").mkdir(exist_ok=True)
    return out / "candidates"


def _candidate(preset, sampling, start, names, x, r, r_initial, J, lo, hi) -> dict:
    head = {"preset": preset, "sampling": "continuous" if sampling is None else sampling,
            "observer_start": start}  # fmt: skip
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
        return {**head, "loss": None, "diverged": True}  # a rollout diverged at the start
    rms = math.sqrt(float(r @ r) / r.size)
    sens = np.linalg.norm(J, axis=0)
    free = sens > 1e-9
    stderr = np.full(len(names), np.inf)
    if free.any():
        cov = np.linalg.pinv(J[:, free].T @ J[:, free])
        stderr[free] = np.sqrt(np.maximum(np.diag(cov), 0.0)) * rms
    at_bound = (x <= lo + 1e-9) | (x >= hi - 1e-9)
    entries = [f"{c}.{a}" for c in CONTROLLERS for a in ("x", "y", "psi")]
    return {
        **head, "diverged": False,
        "params": {n: float(math.exp(v)) for n, v in zip(names, x, strict=True)},
        "loss": float(r @ r) / r.size, "loss_initial": float(r_initial @ r_initial) / r.size,
        "ratio_per_entry": dict(zip(entries, np.exp(r).tolist(), strict=True)),
        "singular_values": np.linalg.svd(J, compute_uv=False).tolist(),
        "identifiability": {
            n: {"sensitivity": float(s), "stderr_log": float(e), "at_bound": bool(b)}
            for n, s, e, b in zip(names, sens, stderr, at_bound, strict=True)
        },
    }  # fmt: skip


def summary_text(fit: dict) -> str:
    """The best fit and every candidate's loss, as text."""
    b = fit["best"]
    if b is None:
        return "every candidate diverged\n"
    lines = [f"best: preset {b['preset']}, sampling {b['sampling']}, observer {b['observer_start']}"
             f", loss {b['loss']:.4f} (from {b['loss_initial']:.4f})"]  # fmt: skip
    for n, v in b["params"].items():
        i = b["identifiability"][n]
        bound = " (at its bound)" if i["at_bound"] else ""
        err = i["stderr_log"]  # inf (null once through JSON): nothing depends on it
        err = "none" if err is None or not math.isfinite(err) else f"{err:.3g} (log)"
        lines.append(f"  {n} = {v:.4g}  sensitivity {i['sensitivity']:.3g}, stderr {err}"
                     f"{bound}")  # fmt: skip
    lines.append(
        "  ours/printed: " + ", ".join(f"{k} {v:.2f}" for k, v in b["ratio_per_entry"].items())
    )
    lines.append("candidates:")
    for c in fit["candidates"]:
        loss = "diverged" if c["loss"] is None else f"loss {c['loss']:.4f}"
        lines.append(f"  {c['preset']:>12} {str(c['sampling']):>10} {c['observer_start']:>13}: "
                     f"{loss}")  # fmt: skip
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    """``python -m tuning.table2_fit --out DIR [--small] [--json]``; exit 2 on a bad argument.

    Args:
        argv: the command line; None for ``sys.argv[1:]``.
    """
    parser = argparse.ArgumentParser(
        prog="python -m tuning.table2_fit", description=__doc__.split("\n")[0]
    )
    parser.add_argument("--out", required=True, help="folder for fit.json")
    parser.add_argument(
        "--small", action="store_true", help="the small fit (SMALL), about 1 minute"
    )
    parser.add_argument("--json", action="store_true", help="print fit.json to stdout")
    args = parser.parse_args(argv)
    # the fit compares sliding-mode errors of ~1e-4 m: float64, as usvjax's CLI runs
    jax.config.update("jax_enable_x64", True)
    try:
        cfg = (SMALL if args.small else FitConfig()).validate()
        out = prepare_output_folder(args.out)
        fit = fit_table2(cfg, out=out)
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    write_json(out / "fit.json", fit)
    (out / "fit.txt").write_text(summary_text(fit))
    print(dumps(fit) if args.json else summary_text(fit), end="\n" if args.json else "")
    return 0


if __name__ == "__main__":
    sys.exit(main())
