"""The scenario's ``[guidance]`` table: path following instead of trajectory tracking.

With a ``[guidance]`` table, ``usvjax run`` follows the waypoint path with LOS, ILOS or
ALOS guidance and the speed and heading autopilot of
:mod:`usvjax.guidance.path_following` instead of tracking the time-parametrised
reference with C1-C4 (:mod:`usvjax.experiments.path_run`). Keys::

    [guidance]            kind = "los" | "ilos" | "alos" | a list of them (each run and
                          compared; any registered law, :mod:`usvjax.guidance.laws`),
                          lookahead, kappa (ILOS), gamma (ALOS), speed (default:
                          [trajectory] speed),
                          acceptance, wn, zeta, wu (GuidanceSpec)

Every element, actuator and sensor table applies with ``[guidance]`` as without (the
autopilot's command goes through the actuators, its measurement through the sensors),
in continuous and sampled mode.
"""

from __future__ import annotations

from usvjax.config.schema import keys_of
from usvjax.guidance.laws import GUIDANCE_LAWS, get_guidance_law
from usvjax.guidance.path_following import GuidanceSpec
from usvjax.validation import real

__all__ = ["parse_guidance"]

_GUIDANCE_KEYS = keys_of("guidance")


def parse_guidance(data: dict, trajectory: dict, mode: str):
    """The scenario's :class:`~usvjax.guidance.path_following.GuidanceSpec` per guidance
    law, validated, or None without a ``[guidance]`` table.

    Args:
        data: the scenario's tables.
        trajectory: its ``[trajectory]`` table.
        mode: its ``[simulation] mode``.
    """
    table = data.get("guidance")
    if table is None:
        return None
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
    return specs
