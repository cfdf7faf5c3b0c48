"""Per-controller gain overrides (``--gains``): parsed, named and checked before any work.

The format is a JSON object mapping controller labels to gain overrides::

    {"C4": {"Kv": 50, "xi": [100, 100, 80]}, "C2": {"Kp": 120}}

Labels are case-insensitive and must name a registered controller; gain names must be
parameters of that controller's gain factory; values are finite numbers or (nested)
lists of them (a string where the factory's default is one, e.g. C4's
``"input_map": "scaled"``); the controller's own checks (signs its method needs, shapes) run on the
result. Anything else is a one-line ``ValueError`` naming the label, gain and value.
"""

from __future__ import annotations

import inspect
import json
import numbers
from pathlib import Path

import numpy as np

from usvjax.controllers import get_controller
from usvjax.validation import real

__all__ = [
    "load_gain_overrides", "validate_gain_overrides", "resolve_gains", "gains_to_json",
    "check_gains_run",
]  # fmt: skip


def _refuse_constant(token: str):
    raise ValueError(f"non-finite number {token} in gains")


def load_gain_overrides(source) -> dict | None:
    """Parse ``source``: None, a dict, inline JSON text (``'{"C4": ...}'``) or a file path."""
    if source is None:
        return None
    if isinstance(source, dict):
        return validate_gain_overrides(source)
    text = str(source)
    if not text.lstrip().startswith("{"):
        try:
            text = Path(text).read_text()
        except OSError as err:
            raise ValueError(f"cannot read gains file {str(source)!r}: {err}") from None
    try:
        data = json.loads(text, parse_constant=_refuse_constant)
    except ValueError as err:
        raise ValueError(f"gains {str(source)[:60]!r} is not valid JSON: {err}") from None
    return validate_gain_overrides(data)


def _check_value(value, where: str, depth: int = 0):
    if isinstance(value, list):
        if depth >= 2 or not value:
            raise ValueError(f"{where} must be a number or a list of numbers, got {value!r}")
        return [_check_value(v, where, depth + 1) for v in value]
    if isinstance(value, (dict, str)) or value is None:
        raise ValueError(f"{where} must be a number or a list of numbers, got {value!r}")
    checked = real(value, where)
    # an integer stays one: integer gains (C4's n_nodes) refuse floats
    return value if isinstance(value, numbers.Integral) else checked


def _gain_names(controller) -> list[str]:
    return list(inspect.signature(controller.default_gains).parameters)


def validate_gain_overrides(data) -> dict[str, dict]:
    """Canonical ``{label: {gain: value}}``; every label, name and value checked."""
    if not isinstance(data, dict):
        raise ValueError('gains must map controller labels to gain objects: {"C4": {...}}')
    out: dict[str, dict] = {}
    for label, overrides in data.items():
        controller = get_controller(label)
        if controller.name in out:
            raise ValueError(f"gains name controller {controller.name} twice")
        if not isinstance(overrides, dict):
            raise ValueError(
                f"gains of {label} must be an object of gain values, got {overrides!r}"
            )
        names = _gain_names(controller)
        unknown = sorted(set(overrides) - set(names))
        if unknown:
            raise ValueError(
                f"unknown gain(s) {unknown} for {controller.name}; its gains are {names}"
            )
        params = inspect.signature(controller.default_gains).parameters
        checked = {
            k: v if isinstance(v, str) and isinstance(params[k].default, str)
            else _check_value(v, f"gain {controller.name}.{k}")
            for k, v in overrides.items()
        }  # fmt: skip
        resolve_gains(controller, checked)  # the controller's own checks (signs, shapes)
        out[controller.name] = checked
    return out


def check_gains_run(gains: dict | None, controllers, where: str = "--gains") -> None:
    """Refuse overrides of a controller that the run does not run (they would be dropped).

    Args:
        gains: canonical overrides (:func:`validate_gain_overrides`), or None.
        controllers: the canonical names of the controllers the run runs.
        where: how the message names the source of the gains.
    """
    unused = sorted(set(gains or {}) - set(controllers))
    if unused:
        raise ValueError(f"{where} set gains of {unused}, which this run does not run "
                         f"(it runs {list(controllers)})")  # fmt: skip


def resolve_gains(controller, overrides: dict | None = None):
    """The controller's default gains with ``overrides``; errors name the controller."""
    controller = get_controller(controller)
    try:
        return controller.default_gains(**(overrides or {}))
    except (TypeError, ValueError) as err:
        raise ValueError(f"gains of {controller.name}: {err}") from None


def gains_to_json(gains) -> dict:
    """A gain pytree as plain lists and numbers (for manifests and gains.json)."""
    return {k: np.asarray(v).tolist() for k, v in gains._asdict().items()}
