"""Path following from a scenario file: the ``[guidance]`` and ``[environment]`` tables.

With a ``[guidance]`` table, ``usvjax run`` follows the waypoint path with LOS or ILOS
guidance and the speed and heading autopilot of :mod:`usvjax.guidance.path_following` instead of
tracking the time-parametrised reference with C1-C4. Keys::

    [guidance]            kind = "los" | "ilos" | "alos" | a list of them (each run and
                          compared; any registered law, :mod:`usvjax.guidance.laws`),
                          lookahead, kappa (ILOS), gamma (ALOS), speed (default:
                          [trajectory] speed),
                          acceptance, wn, zeta, wu (GuidanceSpec)
    [environment.current] speed [m/s], direction_deg (the direction it flows towards;
                          with or without [guidance]); sigma [m/s], time_constant [s]
                          (60), seed, n (50): a Gauss-Markov fluctuation of the speed
                          (:mod:`usvjax.elements.current`)
    [environment.waves]   hs, tp, direction_deg, seed, gamma (3.3), n (100): a JONSWAP sea
                          (:mod:`usvjax.elements.waves`)

Every element, actuator and sensor table applies with ``[guidance]`` as without (the
autopilot's command goes through the actuators, its measurement through the sensors),
in continuous and sampled mode.

The run's metrics per guidance law: mean, max and final |cross-track error|, mean |tau|
and divergence (``metrics.json``, ``metrics.csv``) and the figures ``path.png`` (the
tracks and the waypoints) and ``cross_track.png``.
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

from usvjax.config.schema import keys_of
from usvjax.elements.current import check_current
from usvjax.guidance.laws import GUIDANCE_LAWS, get_guidance_law
from usvjax.guidance.path_following import GuidanceSpec, follow_path, path_of
from usvjax.validation import integer, real

__all__ = ["parse_guidance", "parse_wind", "run_path_following", "path_entry"]

_GUIDANCE_KEYS = keys_of("guidance")


def parse_guidance(data: dict, trajectory: dict, mode: str):
    """``(GuidanceSpecs or None, (V_c, beta_c), waves or None)`` of a scenario's tables,
    validated; ``waves`` is the keyword arguments of
    :func:`~usvjax.elements.waves.wave_components` but the mass.

    Args:
        data: the scenario's tables.
        trajectory: its ``[trajectory]`` table.
        mode: its ``[simulation] mode``.
    """
    env = data.get("environment", {})
    if not isinstance(env, dict):
        raise ValueError(f"[environment] must hold tables [environment.<name>], got {env!r}")
    cur = _subtable(env, "current", keys_of("environment.current"))
    current = check_current(cur.get("speed", 0.0), cur.get("direction_deg", 0.0),
                            "[environment.current]") if cur else (0.0, 0.0)  # fmt: skip
    sea = _subtable(env, "waves", keys_of("environment.waves"))
    waves = None
    if sea:
        for key in ("hs", "tp"):
            if key not in sea:
                raise ValueError(f"[environment.waves] needs {key}")
        waves = {
            "hs": real(sea["hs"], "[environment.waves] hs"),
            "tp": real(sea["tp"], "[environment.waves] tp"),
            "direction": math.radians(real(sea.get("direction_deg", 0.0),
                                           "[environment.waves] direction_deg")),
            "seed": integer(sea.get("seed", 0), "[environment.waves] seed", minimum=0,
                            maximum=2**31 - 1),
            "gamma": real(sea.get("gamma", 3.3), "[environment.waves] gamma"),
            "n": sea.get("n", 100),
            "where": "[environment.waves] ",  # its ranges: check_sea, in wave_components
        }  # fmt: skip
    table = data.get("guidance")
    if table is None:
        return None, current, waves
    if not isinstance(table, dict):
        raise ValueError(f"[guidance] must be a table, got {table!r}")
    unknown = sorted(set(table) - _GUIDANCE_KEYS)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in [guidance]; known: {sorted(_GUIDANCE_KEYS)}")
    if str(trajectory.get("kind", "SET1")).lower() != "waypoints":
        raise ValueError("[guidance] needs [trajectory] kind = 'waypoints' (the legs to follow)")
    for name in ("controllers", "gains"):
        if name in data:
            raise ValueError(f"[{name}] does not apply with [guidance]: path following runs "
                             "the LOS autopilot, not C1-C4")  # fmt: skip
    if data.get("disturbance", {}).get("dm", True) is not False:
        raise ValueError("[guidance] needs [disturbance] dm = false: d_m (44)-(46) is a "
                         "function of tracking errors, which path following has not")  # fmt: skip
    if "eta_dot" in data.get("initial", {}):
        raise ValueError("[initial] eta_dot does not apply with [guidance] (the run starts "
                         "at the guidance speed)")  # fmt: skip
    kinds = table.get("kind", "ilos")
    kinds = [kinds] if isinstance(kinds, str) else kinds
    if not isinstance(kinds, list) or not kinds or any(k not in GUIDANCE_LAWS for k in kinds):
        raise ValueError(f"[guidance] kind must be one of {tuple(GUIDANCE_LAWS)} or a list of "
                         f"them, got {table.get('kind')!r}")  # fmt: skip
    kinds = [get_guidance_law(k).name for k in kinds]
    if len(set(kinds)) != len(kinds):
        raise ValueError(f"[guidance] kind names a law twice: {kinds}")
    numbers = {k: real(v, f"[guidance] {k}") for k, v in table.items() if k != "kind"}
    numbers.setdefault("speed", trajectory["speed"])
    specs = tuple(GuidanceSpec(kind=k, **numbers).validate() for k in kinds)
    return specs, current, waves


_VARYING = {"sigma", "time_constant", "seed", "n"}


def parse_current_variation(data: dict, direction: float):
    """The Gauss-Markov fluctuation of ``[environment.current]`` (``sigma`` [m/s],
    ``time_constant`` [s], ``seed``, ``n``), or None without ``sigma``.

    Args:
        data: the scenario's tables (already checked by :func:`parse_guidance`).
        direction: the current's direction beta_c [rad].
    """
    cur = data.get("environment", {}).get("current", {})
    if "sigma" not in cur:
        extra = sorted(set(cur) & (_VARYING - {"sigma"}))
        if extra:
            raise ValueError(f"[environment.current] {extra} need sigma (the speed's "
                             "standard deviation)")  # fmt: skip
        return None
    from usvjax.elements.current import gauss_markov_current

    where = "[environment.current]"
    return gauss_markov_current(
        real(cur["sigma"], f"{where} sigma"),
        real(cur.get("time_constant", 60.0), f"{where} time_constant"),
        direction,
        integer(cur.get("seed", 0), f"{where} seed", minimum=0, maximum=2**31 - 1),
        integer(cur.get("n", 50), f"{where} n", minimum=1, maximum=10_000),
    )


_WIND_KEYS = keys_of("environment.wind")


def parse_wind(data: dict):
    """The scenario's ``[environment.wind]`` as a
    :class:`~usvjax.elements.wind.WindParams`, or None.

    Args:
        data: the scenario's tables (the hull length defaults to the preset's,
            :data:`~usvjax.elements.wind.HULL_LENGTHS`).
    """
    from usvjax.elements.wind import HULL_LENGTHS, wind_components

    table = _subtable(data.get("environment", {}), "wind", _WIND_KEYS)
    if not table:
        return None
    where = "[environment.wind]"
    if "speed" not in table:
        raise ValueError(f"{where} needs speed")
    preset = data.get("vessel", {}).get("preset", "cybership2")
    if "length" not in table and preset not in HULL_LENGTHS:
        raise ValueError(f"{where} needs length [m] for the vessel preset {preset!r}")
    gusts = table.get("gusts", True)
    if not isinstance(gusts, bool):
        raise ValueError(f"{where} gusts must be true or false, got {gusts!r}")
    areas = {k: real(table[k], f"{where} {k}", positive=True, maximum=1e5)
             for k in ("area_front", "area_lateral") if k in table}  # fmt: skip
    return wind_components(
        real(table["speed"], f"{where} speed"),
        math.radians(real(table.get("direction_deg", 0.0), f"{where} direction_deg")),
        real(table.get("length", HULL_LENGTHS.get(preset, 1.0)), f"{where} length", positive=True,
             maximum=500.0),
        seed=integer(table.get("seed", 0), f"{where} seed", minimum=0, maximum=2**31 - 1),
        gusts=gusts, n=integer(table.get("n", 50), f"{where} n", minimum=1, maximum=10_000),
        **areas,
    )  # fmt: skip


def _subtable(env: dict, name: str, keys: set) -> dict:
    table = env.get(name, {})
    if not isinstance(table, dict):
        raise ValueError(f"[environment.{name}] must be a table, got {table!r}")
    unknown = sorted(set(table) - keys)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in [environment.{name}]; known: {sorted(keys)}")
    return table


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
