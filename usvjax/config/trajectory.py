"""A scenario's ``[trajectory]`` table: a registered trajectory by name, waypoints, or a
user's trajectory imported from a module, which a file alone never does.

``kind = "function"``, ``function = "module:attr"`` imports the module only when the
caller allows it (``--allow-import``, ``load_scenario(..., allow_import=True)``); then
``attr`` must be a :class:`~usvjax.guidance.trajectories.Trajectory`, or a plain Python function
of no arguments returning one, checked before it is called. Anything the import prints
goes to stderr, so ``--json`` stays JSON. A registered entry point
(``usvjax.guidance.trajectories``) needs no import from the file at all.
"""

from __future__ import annotations

import contextlib
import importlib
import inspect
import math
import sys

from usvjax.guidance.trajectories import Trajectory, get_trajectory
from usvjax.guidance.waypoints import waypoint_trajectory

__all__ = ["trajectory_of", "number"]


#: No number of a scenario file is larger than this in magnitude: past it a value is a
#: typo, and its squares and products (a mass times an acceleration) would overflow.
MAX_MAGNITUDE = 1e12


def number(value, key: str, *, positive=False) -> float:
    """``value`` as a finite float of magnitude at most :data:`MAX_MAGNITUDE` (a bool
    or non-number refused), naming ``key``."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{key} must be a number, got {value!r}")
    if abs(value) > MAX_MAGNITUDE or not math.isfinite(value):  # a huge int: no float
        raise ValueError(f"{key} must be finite and within +-{MAX_MAGNITUDE:g}, got {value!r}")
    if positive and value <= 0:
        raise ValueError(f"{key} must be > 0, got {value!r}")
    return float(value)


#: ``module:attr`` specs the caller allowed to import (:func:`load_scenario`'s
#: ``allow_import``, ``--allow-import``): a later parse of the same tables (a sweep's
#: workers) accepts them, and nothing else.
_ALLOWED_IMPORTS: set[str] = set()


def _function_trajectory(spec, allow_import: bool) -> Trajectory:
    if not isinstance(spec, str) or spec.count(":") != 1:
        raise ValueError(f"[trajectory] function must be 'module:function', got {spec!r}")
    if not (allow_import or spec in _ALLOWED_IMPORTS):
        raise ValueError(
            f"[trajectory] function = {spec!r}: a scenario file does not run code; allow "
            "this import with --allow-import (Python: load_scenario(..., allow_import=True)), "
            "or register the trajectory under the entry-point group usvjax.trajectories"
        )
    module, attr = spec.split(":")
    try:
        # an import that prints must not break --json: its output goes to stderr
        with contextlib.redirect_stdout(sys.stderr):
            fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as err:
        raise ValueError(f"[trajectory] function {spec!r} does not import: {err}") from None
    if not isinstance(fn, Trajectory):
        # only a plain Python function that takes no argument is called: a builtin
        # (sys.exit) or a class is refused before it runs
        if not inspect.isfunction(fn) or any(
            p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
            for p in inspect.signature(fn).parameters.values()
        ):
            got = ("a function that takes arguments" if inspect.isfunction(fn)
                   else type(fn).__name__)  # fmt: skip
            raise ValueError(f"[trajectory] function {spec!r} must be a usvjax.Trajectory or "
                             f"a function of no arguments returning one, got {got}")  # fmt: skip
        with contextlib.redirect_stdout(sys.stderr):
            fn = fn()
    if not isinstance(fn, Trajectory):
        raise ValueError(
            f"[trajectory] function {spec!r} must return a usvjax.Trajectory, "
            f"got {type(fn).__name__}"
        )
    _ALLOWED_IMPORTS.add(spec)
    return fn


def trajectory_of(table: dict, allow_import: bool = False) -> Trajectory:
    """The reference of a ``[trajectory]`` table, validated.

    Args:
        table: the table (its keys already checked against the known ones).
        allow_import: let ``kind = "function"`` import its module
            (:func:`~usvjax.config.scenario.load_scenario`).
    """
    kind = table.get("kind", "SET1")
    if not isinstance(kind, str):
        raise ValueError(f"[trajectory] kind must be a string, got {kind!r}")
    waypoint_keys = {"points", "speed", "turn_radius", "closed", "name"}
    if kind.lower() != "waypoints" and waypoint_keys & set(table):
        extra = sorted(waypoint_keys & set(table))
        raise ValueError(f"[trajectory] {extra} only apply to kind = 'waypoints'")
    if kind.lower() != "function" and "function" in table:
        raise ValueError("[trajectory] function only applies to kind = 'function'")
    if kind.lower() == "waypoints":
        for key in ("points", "speed", "turn_radius"):
            if key not in table:
                raise ValueError(f"[trajectory] kind = 'waypoints' needs {key}")
        closed = table.get("closed", False)
        if not isinstance(closed, bool):
            raise ValueError(f"[trajectory] closed must be true or false, got {closed!r}")
        points = table["points"]
        if not isinstance(points, list) or not all(
            isinstance(p, list) and len(p) == 2 for p in points
        ):
            raise ValueError(f"[trajectory] points must be [[x, y], ...], got {points!r}")
        points = [[number(c, f"[trajectory] points[{i}]") for c in p] for i, p in
                  enumerate(points)]  # fmt: skip
        return waypoint_trajectory(
            points,
            number(table["speed"], "[trajectory] speed", positive=True),
            number(table["turn_radius"], "[trajectory] turn_radius", positive=True),
            closed=closed,
            name=table.get("name", "waypoints"),
        )
    if kind.lower() == "function":
        if "function" not in table:
            raise ValueError("[trajectory] kind = 'function' needs function = 'module:function'")
        return _function_trajectory(table["function"], allow_import)
    return get_trajectory(kind)
