"""The scenario's built-in ``[environment.*]`` tables: the current, the sea, the wind.

Keys::

    [environment.current] speed [m/s], direction_deg (the direction it flows towards);
                          sigma [m/s], time_constant [s] (60), seed, n (50): a
                          Gauss-Markov fluctuation of the speed (:mod:`usvjax.elements.current`)
    [environment.waves]   hs, tp, direction_deg, seed, gamma (3.3), n (100): a JONSWAP sea
                          (:mod:`usvjax.elements.waves`)
    [environment.wind]    speed, direction_deg, length, seed, gusts, n, area_front,
                          area_lateral (:mod:`usvjax.elements.wind`)

Each table's keys are checked here and its numbers by the element's own check
(:func:`~usvjax.elements.current.check_current`,
:func:`~usvjax.elements.waves.check_sea` inside ``wave_components``), the rule the Python
API meets too. A registered element's table (``[environment.wave_drift]``) is its kind's
(:mod:`usvjax.elements.base`).
"""

from __future__ import annotations

import math

from usvjax.config.schema import keys_of
from usvjax.elements.current import check_current
from usvjax.validation import integer, real

__all__ = ["parse_current_and_waves", "parse_current_variation", "parse_wind"]


def parse_current_and_waves(data: dict):
    """``((V_c, beta_c), waves or None)`` of a scenario's tables, validated; ``waves`` is
    the keyword arguments of :func:`~usvjax.elements.waves.wave_components` but the mass.

    Args:
        data: the scenario's tables.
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
    return current, waves


_VARYING = {"sigma", "time_constant", "seed", "n"}


def parse_current_variation(data: dict, direction: float):
    """The Gauss-Markov fluctuation of ``[environment.current]`` (``sigma`` [m/s],
    ``time_constant`` [s], ``seed``, ``n``), or None without ``sigma``.

    Args:
        data: the scenario's tables (already checked by :func:`parse_current_and_waves`).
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
