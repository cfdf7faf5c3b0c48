"""The scenario file's format: every table, every key, its meaning, unit and default.

The parser takes each table's known keys from :data:`TABLES` (an unknown key is refused
naming the known ones), and the documentation's format page is generated from it, so the
two cannot drift. The checks of the values themselves (types, ranges) live in the
parsers beside each table, one rule for the TOML and the Python API; the ranges written
here are what those checks enforce. A registered element's table
``[environment.<name>]`` takes its keys from its :class:`~usvjax.elements.ElementKind`.
"""

from __future__ import annotations

__all__ = ["TABLES", "keys_of", "format_markdown"]

#: ``{table: {key: description}}``; the description gives the unit, the default in
#: parentheses and the range.
TABLES: dict[str, dict[str, str]] = {
    "simulation": {
        "dt": "RK4 step [s], > 0 (1e-3)",
        "t_final": "horizon [s], > 0, a whole number of periods (the trajectory's own)",
        "mode": '"continuous" or "sampled" ("continuous")',
        "ts": "sample time [s] of sampled mode, a whole multiple of dt (0.01)",
        "dtype": '"float64" or "float32" ("float64")',
    },
    "vessel": {
        "preset": 'a vessel preset: "cybership2", "paper_table1", "otter" or a registered '
        'one ("cybership2")',
        "<field>": "any VesselParams coefficient as an override (m, Iz, xg, X_udot, ..., "
        "N_rr), finite; m, Iz > 0 and M' (8) positive definite",
        "file": "a TOML file whose [vessel] table (e.g. usvjax identify's vessel.toml) is "
        "read under this table's keys; relative to the scenario",
        "family": '"3dof" (VesselParams, (7)-(10)) or "mmg" (the MMG standard model, '
        'usvjax.vessels.mmg: preset "kvlcc2", its keys and rho; driven by a log with '
        "[replay], fitted by usvjax identify, or in the closed loop on "
        '[actuators.propeller_rudder]) ("3dof")',
    },
    "model": {
        "preset": "the controllers' nominal model, the same keys as [vessel], 3-DOF (default: "
        "the vessel; for an MMG ship its linear model at the guidance speed, "
        "usvjax.vessels.mmg_hull.linear_model)",
        "<field>": "any VesselParams coefficient as an override",
        "file": "a vessel file, as in [vessel]",
    },
    "trajectory": {
        "kind": '"SET1", "SET2", "waypoints", "function" or a registered trajectory ("SET1")',
        "points": "waypoints [[x, y], ...] [m], at least two (kind = waypoints)",
        "speed": "speed along the path [m/s], > 0 (kind = waypoints)",
        "turn_radius": "radius of the arcs at the waypoints [m], >= 0 (kind = waypoints)",
        "closed": "return to the first waypoint (false)",
        "name": "the mission's name in figures and files",
        "function": '"module:attr" returning a Trajectory; imported only with '
        "--allow-import (kind = function)",
    },
    "disturbance": {
        "dm": "d_m (44)-(46): true, false, a scale or three (true)",
        "ds": "d_s (47): true, false, a scale or three (true)",
        "ds_phase": "(3, 2) phase offsets [rad] of d_s's harmonics (zero: the paper's)",
    },
    "controllers": {"list": 'controllers to run (["C2", "C3", "C4"])'},
    "gains": {"<controller>": "a table [gains.<C>] of gain overrides (Kv = 50.0, or three)"},
    "replay": {
        "log": "a logged run (CSV: t, x, y, psi, u, v, r and the inputs), relative to the "
        "scenario; the vessel is driven by its inputs from its first state",
        "inputs": '"tau" (X, Y, N) or "otter_propellers" (n1, n2 [rad/s]) ("tau")',
        "hold": '"zoh" or "linear", the inputs between samples ("zoh")',
        "substeps": "RK4 steps per log sample, in [1, 1000] (10)",
        "columns": 'a table renaming the log\'s columns: <ours> = "<header>"',
    },
    "initial": {
        "eta": "initial pose [x, y, psi] [m, m, rad] (the trajectory's start)",
        "eta_dot": "initial earth-frame velocity [m/s, m/s, rad/s] (the trajectory's)",
    },
    "guidance": {
        "kind": '"los", "ilos", "alos" or a list of them ("ilos"); path following instead '
        "of tracking: needs a waypoint path, dm = false, no [controllers] or [gains]",
        "lookahead": "LOS lookahead Delta [m], > 0 (5)",
        "kappa": "ILOS integral gain, > 0 for ILOS (0.1)",
        "gamma": "ALOS adaptation gain [rad/(m s)], > 0 for ALOS (0.01)",
        "speed": "surge speed U [m/s], > 0 (the path's)",
        "acceptance": "distance before a leg's end where the next takes over [m], >= 0 (0)",
        "wn": "heading autopilot natural frequency [rad/s], > 0 (2)",
        "zeta": "heading autopilot damping ratio, > 0 (1)",
        "wu": "surge speed loop bandwidth [1/s], > 0 (1)",
    },
    "environment.current": {
        "speed": "current speed V_c [m/s], in [0, 10] (0)",
        "direction_deg": "the direction it flows towards [deg] (0)",
        "sigma": "standard deviation of a Gauss-Markov speed about speed [m/s], in [0, 5]",
        "time_constant": "its time constant [s], > 0 (60)",
        "seed": "its realisation's seed, in [0, 2^31 - 1] (0)",
        "n": "its number of sinusoids, in [1, 10^4] (50)",
    },
    "environment.waves": {
        "hs": "significant wave height H_s [m], in [0, 30] (required)",
        "tp": "peak period T_p [s], in [0.1, 40] (required)",
        "direction_deg": "the direction the waves travel towards [deg] (0)",
        "seed": "the realisation's seed, in [0, 2^31 - 1] (0)",
        "gamma": "JONSWAP peak enhancement, in [1, 10]; 1 is Pierson-Moskowitz (3.3)",
        "n": "number of components, in [1, 10^4] (100)",
    },
    "environment.wind": {
        "speed": "mean wind speed [m/s], in [0, 100] (required)",
        "direction_deg": "the direction it blows towards [deg] (0)",
        "gusts": "NORSOK N-003 gusts (true)",
        "seed": "the gusts' seed (0)",
        "n": "number of gust components, in [1, 10^4] (50)",
        "length": "hull length [m], in (0, 500] (the preset's)",
        "area_front": "frontal windage area [m^2], in (0, 1e5] (0.02 L^2)",
        "area_lateral": "lateral windage area [m^2], in (0, 1e5] (0.08 L^2)",
    },
    "actuators": {
        "max_tau": "per-axis limit of the delivered [X, Y, N] [N, N, N m], one number or "
        "three, > 0",
        "smoothing": "relative width of a smooth clip (max_tau's and the thrusters'), in (0, 1]",
        "time_constant": "first-order thrusters' time constant [s], one or three, >= dt",
        "rate_limit": "bound of the delivered force's rate [N/s, N/s, N m/s] (needs time_constant)",
        "thrusters": "[[actuators.thrusters]] tables, one per thruster (at least two, "
        "spanning X, Y and N, or X and N with no sway force: underactuated, for [guidance])",
    },
    "actuators.thrusters": {
        "x": "body position [m]",
        "y": "body position [m]",
        "angle_deg": "the direction it pushes [deg]",
        "max": "its thrust limit [N], > 0",
        "min": "its thrust limit astern [N], < 0 (-max)",
    },
    "sensors": {
        "eta_std": "noise std of the measured pose [m, m, rad], one or three, in [0, 1e3] (0)",
        "eta_dot_std": "noise std of the measured velocity, one or three, in [0, 1e3] (0)",
        "seed": "the noise's seed (0)",
        "delay": "measurement delay [s], a whole multiple of ts below the horizon (sampled mode)",
    },
}


def keys_of(table: str) -> set[str]:
    """The keys the parser accepts in ``table`` (``<...>`` entries stand for many)."""
    return {k for k in TABLES[table] if not k.startswith("<")}


def format_markdown() -> str:
    """The format page: one section per table, a row per key; then the registered
    elements' tables."""
    from usvjax.elements import ELEMENTS

    def cell(text):  # "[m]" beside "[x, y]" would read as a Markdown reference link
        return text.replace("[", "\\[").replace("|", "\\|")

    lines = []
    for table, keys in TABLES.items():
        head = f"[[{table}]]" if table == "actuators.thrusters" else f"[{table}]"
        lines += [f"### `{head}`", "", "| key | meaning |", "|---|---|"]
        lines += [f"| `{k}` | {cell(v)} |" for k, v in keys.items()]
        lines.append("")
    for name in sorted(ELEMENTS):
        kind = ELEMENTS[name]
        lines += [f"### `[{kind.section}.{kind.name}]` (a registered element)", "",
                  cell(kind.summary), "", "| key | meaning |", "|---|---|"]  # fmt: skip
        lines += [f"| `{k}` | {cell(kind.keys_doc.get(k, ''))} |" for k in sorted(kind.keys)]
        lines.append("")
    return "\n".join(lines)
