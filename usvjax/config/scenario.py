"""Scenario files: one TOML file describes a run (grid, vessel, model, reference,
disturbances, controllers and their gains, initial state), read with ``tomllib``.

Every key is checked before anything is built: an unknown table or key, a wrong type,
a non-finite number or a bad value is a ``ValueError`` naming it (``usvjax run`` turns
it into one line and exit code 2). The keys (docs/reference/scenario-format.md)::

    [simulation]  dt, t_final, mode ("continuous" | "sampled"), ts, dtype
    [vessel]      preset, and any VesselParams field as an override
    [model]       the controller's nominal model, the same keys (default: the vessel)
    [trajectory]  kind = "SET1" | "SET2" | "waypoints" | "function" (or a registered
                  trajectory's name); waypoints: points, speed, turn_radius, closed;
                  function: function = "module:function" returning a Trajectory
                  (imported only when the caller allows it: ``allow_import``)
    [disturbance] dm, ds (true/false, a scale or three), ds_phase ((3, 2) radians)
    [controllers] list = ["C2", "C4", ...]
    [gains.<C>]   gain overrides of controller <C>
    [initial]     eta, eta_dot (default: the trajectory's own)
    [guidance]    path following instead of tracking (:mod:`usvjax.config.guidance`)
    [environment] [environment.current] speed, direction_deg; [environment.waves] hs, tp,
                  direction_deg, seed, gamma, n; [environment.wind] speed, direction_deg,
                  gusts, seed, n, length, area_front, area_lateral (usvjax.elements.wind)
    [actuators]   max_tau = [X, Y, N]: per-axis limit of the delivered force and moment;
                  smoothing: a smooth clip of that relative width (for gradients);
                  time_constant [s], rate_limit: first-order thrusters
                  (usvjax.elements.actuators); [[actuators.thrusters]] x, y, angle_deg,
                  max: allocation (usvjax.elements.allocation)
    [sensors]     eta_std, eta_dot_std (one number or three), seed: measurement noise;
                  delay [s]: measurement delay in sampled mode (a multiple of ts)
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import NamedTuple

from usvjax.config.actuators import limits_of, smoothing_of, thrusters_of
from usvjax.config.environment import parse_current_and_waves, parse_current_variation, parse_wind
from usvjax.config.gains import validate_gain_overrides
from usvjax.config.guidance import parse_guidance
from usvjax.config.replay import ReplaySpec, check_replay_vessel, replay_of, resolve_log_path
from usvjax.config.schema import keys_of
from usvjax.config.sensors import delay_of, sensor_noise_of
from usvjax.config.trajectory import number, trajectory_of
from usvjax.config.vessel import VESSEL_KEYS, inline_vessel_files, model_of, read_toml, vessel_or
from usvjax.controllers import get_controller
from usvjax.elements import ElementContext, elements_from_environment, elements_of_section
from usvjax.elements.allocation import check_tracking
from usvjax.elements.base import section_kinds
from usvjax.elements.plant import DisturbanceParams, check_actuator_step, disturbance
from usvjax.elements.waves import wave_components
from usvjax.guidance.trajectories import Trajectory, get_trajectory
from usvjax.simulation.modes import MODES, Continuous, Mode, Sampled, as_mode, check_grid
from usvjax.vessels.hull import VesselParams, make_vessel
from usvjax.vessels.mmg import MMGShip

__all__ = [
    "Scenario", "Setting", "as_scenario", "tables_of", "load_scenario", "parse_scenario",
    "scenario_dtype", "setting_of",
    "apply_file",
]  # fmt: skip

_KEYS = {t: keys_of(t) for t in ("simulation", "trajectory", "disturbance", "controllers",
                                  "initial", "actuators", "sensors")}  # fmt: skip
_KEYS |= {"vessel": VESSEL_KEYS, "model": keys_of("model") | set(VesselParams._fields)}
_TABLES = set(_KEYS) | {"gains", "guidance", "environment", "replay"}


@dataclass(frozen=True)
class Scenario:
    """A validated scenario (:func:`load_scenario`).

    Attributes:
        trajectory: the reference (its horizon is the run's unless ``t_final`` is set).
        controllers: controller names, in the file's order.
        gains: ``{controller: {gain: value}}`` overrides.
        plant, model: the true vessel and the controller's nominal one.
        dist: the disturbances.
        dt, t_final, mode: the grid (``t_final`` None: the trajectory's); ``mode`` a mode
            object, :class:`~usvjax.simulation.modes.Continuous` or ``Sampled(ts, delay)``
            (``delay``: the measurement delay in samples).
        dtype: "float64" or "float32".
        eta0, eta_dot0: the initial state, or None for the trajectory's.
        guidance: path following's :class:`~usvjax.guidance.path_following.GuidanceSpec` per
            law, or None (trajectory tracking).
        current: ``(V_c, beta_c)`` of ``[environment.current]`` (path following).
        source: the parsed file, as read (for the run folder's record).
        replay: the ``[replay]`` run (:mod:`usvjax.config.replay`), or None; with it only
            ``plant`` is read besides.
    """

    trajectory: Trajectory
    controllers: tuple[str, ...]
    gains: dict
    plant: VesselParams
    model: VesselParams
    dist: DisturbanceParams
    dt: float = 1e-3
    t_final: float | None = None
    mode: Mode = Continuous()
    dtype: str = "float64"
    eta0: tuple | None = None
    eta_dot0: tuple | None = None
    guidance: tuple | None = None
    current: tuple = (0.0, 0.0)
    source: dict = field(default_factory=dict, compare=False)
    replay: ReplaySpec | None = None


def load_scenario(path: str | Path, allow_import: bool = False) -> Scenario:
    """Read and validate a scenario file.

    Args:
        path: the TOML file.
        allow_import: let ``[trajectory] kind = "function"`` import its module (the
            file alone never runs code; the CLI's ``--allow-import``).

    Raises:
        ValueError: the file cannot be read or parsed, or the first bad key, named.
    """
    path = Path(path)
    data = inline_vessel_files(read_toml(path, "scenario"), path.parent)
    data = resolve_log_path(data, path.parent)
    return parse_scenario(data, where=str(path), allow_import=allow_import)


def scenario_dtype(path: str | Path) -> str:
    """A scenario file's ``[simulation] dtype``, read before JAX makes any array.

    Args:
        path: the TOML file.
    """
    sim = read_toml(path, "scenario").get("simulation", {})
    dtype = sim.get("dtype", "float64") if isinstance(sim, dict) else "float64"
    if dtype not in ("float64", "float32"):
        raise ValueError(f"[simulation] dtype must be 'float64' or 'float32', got {dtype!r}")
    return dtype


def _triple(value, key: str) -> tuple[float, float, float]:
    if not isinstance(value, list) or len(value) != 3:
        raise ValueError(f"{key} must be a list of three numbers, got {value!r}")
    return tuple(number(v, f"{key}[{i}]") for i, v in enumerate(value))


def _table(data: dict, name: str) -> dict:
    table = data.get(name, {})
    if not isinstance(table, dict):
        raise ValueError(f"[{name}] must be a table, got {table!r}")
    known = _KEYS[name]
    if name in ("actuators", "sensors"):  # and the registered elements' tables
        registered = section_kinds(name)
        known = known | {k for k in table if k.casefold() in registered}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ValueError(f"unknown key(s) {unknown} in [{name}]; known: {sorted(_KEYS[name])}")
    return table


def _scale(value, key: str):
    if isinstance(value, bool):
        return value
    if isinstance(value, list):
        return list(_triple(value, key))
    return number(value, key)


def _elements(data: dict, sections: dict, context: ElementContext) -> tuple:
    """The registered elements of ``[environment.*]`` and of the checked ``sections``
    (``{"actuators": table, "sensors": table}``: ``[actuators.*]``, ``[sensors.*]``)."""
    found = elements_from_environment(data.get("environment", {}), context)
    for section, table in sections.items():
        found = found + elements_of_section(table, section, context)
    return found


def parse_scenario(data: dict, where: str = "scenario", allow_import: bool = False) -> Scenario:
    """Validate a parsed scenario (a dict as ``tomllib`` gives it).

    Args:
        data: the scenario's tables.
        where: how the errors name the source.
        allow_import: as in :func:`load_scenario`.
    """
    unknown = sorted(set(data) - _TABLES)
    if unknown:
        raise ValueError(f"unknown table(s) {unknown} in {where}; known: {sorted(_TABLES)}")
    if "replay" in data:  # the vessel driven by a log's inputs: no loop to configure
        spec = replay_of(data)
        plant = vessel_or(_table(data, "vessel"), "vessel")
        check_replay_vessel(spec, plant)
        return Scenario(trajectory=get_trajectory("SET1"), controllers=(), gains={},
                        plant=plant, model=plant, dist=disturbance(False, False),
                        dtype=data.get("simulation", {}).get("dtype", "float64"),
                        source=data, replay=spec)  # fmt: skip
    sim = _table(data, "simulation")
    mode = sim.get("mode", "continuous")
    if mode not in MODES:
        raise ValueError(f"[simulation] mode must be one of {MODES}, got {mode!r}")
    dtype = sim.get("dtype", "float64")
    if dtype not in ("float64", "float32"):
        raise ValueError(f"[simulation] dtype must be 'float64' or 'float32', got {dtype!r}")
    dt = number(sim.get("dt", 1e-3), "[simulation] dt", positive=True)
    t_final = sim.get("t_final")
    t_final = None if t_final is None else number(t_final, "[simulation] t_final", positive=True)
    ts = sim.get("ts", 0.01 if mode == "sampled" else None)
    if ts is not None:
        if mode != "sampled":
            raise ValueError("[simulation] ts needs mode = 'sampled'")
        ts = number(ts, "[simulation] ts", positive=True)
    plant = vessel_or(_table(data, "vessel"), "vessel")
    guidance = parse_guidance(data, data.get("trajectory", {}), mode)
    model = model_of(_table(data, "model"), plant, guidance)
    trajectory = trajectory_of(_table(data, "trajectory"), allow_import)
    sensors = _table(data, "sensors")
    delay = delay_of(sensors, mode, ts)
    grid = check_grid(dt, trajectory.t_final if t_final is None else t_final,
                      Sampled(ts, delay) if mode == "sampled" else as_mode(mode),
                      explicit_horizon=t_final is not None)  # fmt: skip
    dist_table = _table(data, "disturbance")
    act = _table(data, "actuators")
    current, sea = parse_current_and_waves(data)
    varying = parse_current_variation(data, current[1])
    smoothing = smoothing_of(act)  # of max_tau's clips and of the thrusters'
    waves = None if sea is None else wave_components(mass=float(plant.m), **sea)
    dist = disturbance(
        dm=_scale(dist_table.get("dm", True), "[disturbance] dm"),
        ds=_scale(dist_table.get("ds", True), "[disturbance] ds"),
        ds_phase=dist_table.get("ds_phase"),
        current=current if current[0] > 0 or varying is not None else None,
        current_variation=varying,
        max_tau=limits_of(act, "max_tau"),
        time_constant=limits_of(act, "time_constant"),
        rate_limit=limits_of(act, "rate_limit"),
        tau_smoothing=smoothing if "max_tau" in act else None,
        thrusters=thrusters_of(act),
        waves=waves,
        noise=sensor_noise_of(sensors),
        wind=parse_wind(data),
        elements=_elements(
            data,
            {"actuators": act, "sensors": sensors},
            ElementContext(
                str(_table(data, "vessel").get("preset", "cybership2")).lower(), plant, waves
            ),
        ),
    )
    check_actuator_step(dist, dt)
    if guidance is None:
        check_tracking(dist, "trajectory tracking (C1-C4)")
    ctrl_table = _table(data, "controllers")
    names = ctrl_table.get("list", ["C2", "C3", "C4"])
    if not isinstance(names, list) or not names or not all(isinstance(c, str) for c in names):
        raise ValueError(f"[controllers] list must be a non-empty list of names, got {names!r}")
    controllers = tuple(get_controller(c).name for c in names)
    if len(set(controllers)) != len(controllers):
        raise ValueError(f"[controllers] list names a controller twice: {names}")
    gains_table = data.get("gains", {})
    if not isinstance(gains_table, dict):
        raise ValueError(f"[gains] must hold tables [gains.<controller>], got {gains_table!r}")
    gains = validate_gain_overrides(gains_table)
    unused = sorted(set(gains) - set(controllers))
    if unused:
        raise ValueError(f"[gains] of {unused}, which [controllers] list does not run")
    init = _table(data, "initial")
    eta0 = _triple(init["eta"], "[initial] eta") if "eta" in init else None
    eta_dot0 = _triple(init["eta_dot"], "[initial] eta_dot") if "eta_dot" in init else None
    return Scenario(
        trajectory=trajectory, controllers=controllers, gains=gains, plant=plant, model=model,
        dist=dist, dt=dt, t_final=t_final, mode=grid, dtype=dtype, eta0=eta0,
        eta_dot0=eta_dot0, guidance=guidance, current=current, source=data,
    )  # fmt: skip


class Setting(NamedTuple):
    """Where a sweep or a tuning run happens: the reference, the nominal vessel (the
    controllers' model and the centre the plants vary around), the initial state and
    the actuators every sample shares (a file's ``[actuators]``; None: none)."""

    trajectory: Trajectory
    nominal: VesselParams
    eta0: tuple
    eta_dot0: tuple
    actuators: DisturbanceParams | None = None


def as_scenario(file: Scenario | dict | None) -> Scenario | None:
    """The validated :class:`Scenario` of ``file``: itself, or a file's tables parsed (the
    one parse of a dict that the Python API passes; the command line passes the Scenario
    :func:`load_scenario` made). None stays None."""
    if file is None or isinstance(file, Scenario):
        return file
    if not isinstance(file, dict):
        raise ValueError(f"file must be a Scenario or a scenario's tables (a dict), got {file!r}")
    return parse_scenario(file)


def tables_of(file: Scenario | dict | None) -> dict | None:
    """The tables a scenario was parsed from (what a run's record carries)."""
    return file.source if isinstance(file, Scenario) else file


def setting_of(trajectory: str, preset: str, file: Scenario | dict | None) -> Setting:
    """The :class:`Setting` of a trajectory name and a preset, or of a scenario.

    Args:
        trajectory: a registered trajectory's name (``file`` None).
        preset: a vessel preset's name (``file`` None).
        file: a :class:`Scenario` (or a scenario file's tables, parsed here).
    """
    if file is None:
        traj = get_trajectory(trajectory)
        return Setting(traj, make_vessel(preset), traj.eta0, traj.eta_dot0)
    sc = as_scenario(file)
    file = sc.source  # which tables the file gives, beside what they hold
    if sc.guidance is not None:
        raise ValueError("a scenario with [guidance]: tracking sweeps and tuning run C1-C4; "
                         "its laws are swept by usvjax.experiments.path_sweep and tuned by "
                         "tuning.path_tune (usvjax sweep and tune pick them)")  # fmt: skip
    if isinstance(sc.plant, MMGShip):
        raise ValueError("an MMG ship ([vessel] family = 'mmg') is swept and tuned under the "
                         "path autopilot ([guidance]); tracking sweeps and tuning vary a "
                         "3-DOF vessel")  # fmt: skip
    # the variation model draws the plants and disturbances around the nominal: a file
    # that sets them otherwise would be silently overruled, so it is refused
    if "model" in file:
        raise ValueError("a scenario's [model] table: a sweep or a tuning run uses the "
                         "[vessel] as the controllers' model; remove [model]")  # fmt: skip
    for name, flags in (("environment", "--sea-states, --current"), ("sensors", "--eta-std")):
        if name in file:
            raise ValueError(f"a scenario's [{name}] table: in a sweep or a tuning run the "
                             f"variation model draws it ({flags}); remove [{name}]")  # fmt: skip
    if any(v is not True for v in file.get("disturbance", {}).values()):
        raise ValueError("a scenario's [disturbance] other than dm = ds = true: the variation "
                         "model sets the disturbances (--no-dm, --dm-scale)")  # fmt: skip
    # a file without a trajectory kind takes the caller's (the flag's), as apply_file does
    traj = sc.trajectory if "kind" in file.get("trajectory", {}) else get_trajectory(trajectory)
    actuators = sc.dist if "actuators" in file else None
    return Setting(traj, sc.plant, sc.eta0 or traj.eta0, sc.eta_dot0 or traj.eta_dot0, actuators)


#: Where a scenario file sets each field of a sweep or tuning config.
_FILE_KEYS = {"trajectory": ("trajectory", "kind"), "dt": ("simulation", "dt"),
              "mode": ("simulation", "mode"),
              "t_final": ("simulation", "t_final"), "gains": ("gains", None),
              "controllers": ("controllers", "list"), "preset": ("vessel", "preset")}  # fmt: skip


def apply_file(config, file_fields: tuple[str, ...]):
    """``config`` (a dataclass with a ``file`` field) with its grid, trajectory name,
    gains and controllers taken from its scenario file; a field the file sets, set to
    something else than its default and the file's value, is a ``ValueError`` naming
    it; a field the file leaves out keeps the config's value. (The command line also
    refuses a flag given explicitly at its default against a file that sets it
    otherwise: :mod:`usvjax.cli.flags`.)

    Args:
        config: a :class:`~usvjax.experiments.sweep.SweepConfig` or a ``tuning.loss.TuningSetup``.
        file_fields: the fields the file sets (of ``trajectory``, ``dt``, ``mode`` (its
            sample time with it), ``t_final``, ``gains``, ``controllers``, ``preset``).
    """
    if config.file is None:
        return config
    sc = as_scenario(config.file)
    tables = sc.source
    from_file = {
        "trajectory": sc.trajectory.name, "dt": sc.dt, "mode": sc.mode,
        "t_final": sc.t_final, "gains": sc.gains or None, "controllers": sc.controllers,
        "preset": tables.get("vessel", {}).get("preset", "cybership2"),
    }  # fmt: skip
    defaults = {f.name: f.default for f in fields(config)}
    taken = {}
    for name in file_fields:
        # a field the file leaves out is the config's (the flag's, given or default)
        where, key = _FILE_KEYS[name]
        given = where in tables and (key is None or key in tables[where])
        if name == "mode" and "ts" in tables.get("simulation", {}):
            given = True  # a sample time belongs to its mode
        value = getattr(config, name)
        if name == "mode":
            value = as_mode(value)  # the Python API's "continuous" is Continuous()
        if not given:
            continue
        if value != defaults[name] and value != from_file[name]:
            raise ValueError(
                f"{name} = {value!r} conflicts with the scenario file's {from_file[name]!r} "
                "(leave it out: the file sets it)"
            )
        taken[name] = from_file[name]
    return replace(config, file=sc, **taken)
