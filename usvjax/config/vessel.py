"""``[vessel]`` and ``[model]``: a vessel from a preset and overrides, or from a file.

A table names a preset (``family = "3dof"``: :func:`~usvjax.vessels.hull.make_vessel`'s,
with any :class:`~usvjax.vessels.hull.VesselParams` coefficient; ``family = "mmg"``:
:func:`~usvjax.vessels.mmg.kvlcc2`'s keys) or a ``file`` whose ``[vessel]`` table it reads
(``usvjax identify``'s ``vessel.toml``). One rule for scenarios and identification specs.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from usvjax.config.schema import keys_of
from usvjax.config.trajectory import number
from usvjax.vessels.hull import VesselParams, make_vessel
from usvjax.vessels.mmg import MMG_TABLE, MMGShip
from usvjax.vessels.mmg_hull import linear_model

__all__ = ["VESSEL_KEYS", "vessel_of_table", "vessel_or", "model_of", "inline_vessel_files",
           "read_toml"]  # fmt: skip

#: Every key a ``[vessel]`` table may hold: the schema's, VesselParams' fields, the MMG
#: table's and its water density.
VESSEL_KEYS = keys_of("vessel") | set(VesselParams._fields) | MMG_TABLE | {"rho"}


def read_toml(path: str | Path, what: str = "file") -> dict:
    """A TOML file's tables; an unreadable or invalid file is one line naming it (and
    ``what`` it was to be: "scenario", "vessel file")."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise ValueError(f"cannot read {what} {path}: {err.strerror}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ValueError(f"{path} is not valid TOML: {err}") from None


def vessel_of_table(table: dict, name: str = "vessel", base: Path | None = None):
    """``(table, vessel)`` of a ``[vessel]``-like table: ``file`` (a TOML file with a
    ``[vessel]`` table, as ``usvjax identify`` writes; relative to ``base``, default the
    working folder) read and merged under the table's own keys, then the preset and its
    overrides checked (:func:`~usvjax.vessels.hull.make_vessel`). The returned table
    holds the numbers, not the path, so what carries it (a run's manifest) carries them.

    Args:
        table: the table's keys.
        name: the table's name, for messages.
        base: the folder a relative ``file`` is in.
    """
    if not isinstance(table, dict):
        raise ValueError(f"[{name}] must be a table, got {table!r}")
    table = dict(table)
    if "file" in table:
        ref = table.pop("file")
        if not isinstance(ref, str) or not ref:
            raise ValueError(f"[{name}] file must be a path, got {ref!r}")
        path = Path(ref)
        path = path if path.is_absolute() else (Path.cwd() if base is None else base) / path
        inner = read_toml(path, "vessel file").get("vessel")
        if not isinstance(inner, dict):
            raise ValueError(f"[{name}] file {ref}: no [vessel] table")
        if "file" in inner:
            raise ValueError(f"[{name}] file {ref}: its [vessel] names another file")
        unknown = sorted(set(inner) - VESSEL_KEYS)
        if unknown:
            raise ValueError(f"[{name}] file {ref}: unknown key(s) {unknown}")
        table = {**inner, **table}
    family = table.get("family", "3dof")
    if family not in ("3dof", "mmg"):
        raise ValueError(f"[{name}] family must be '3dof' or 'mmg', got {family!r}")
    preset = table.get("preset", "cybership2" if family == "3dof" else "kvlcc2")
    if not isinstance(preset, str):
        raise ValueError(f"[{name}] preset must be a string, got {preset!r}")
    rest = {k: v for k, v in table.items() if k not in ("preset", "family")}
    if family == "mmg":  # the MMG standard model (usvjax.vessels.mmg)
        from usvjax.vessels.mmg import MMG_TABLE, kvlcc2

        if preset != "kvlcc2":
            raise ValueError(f"[{name}] an MMG ship's preset is 'kvlcc2', got {preset!r}")
        unknown = sorted(set(rest) - MMG_TABLE - {"rho"})
        if unknown:
            raise ValueError(f"unknown MMG key(s) {unknown} in [{name}]; known: "
                             f"{sorted(MMG_TABLE | {'rho'})}")  # fmt: skip
        positive = ("L", "d", "D_p", "A_R", "m", "rho", "A_F", "A_L", "rho_a")
        values = {k: number(v, f"[{name}] {k}", positive=k in positive)
                  for k, v in rest.items()}  # fmt: skip
        return table, kvlcc2(**values)
    overrides = {k: number(v, f"[{name}] {k}") for k, v in rest.items()}
    return table, make_vessel(preset, **overrides)


def vessel_or(table: dict, name: str, default: VesselParams | None = None):
    """The table's vessel, or ``default`` for an empty table (a ``[model]`` left out)."""
    if not table and default is not None:
        return default
    return vessel_of_table(table, name)[1]


def inline_vessel_files(data: dict, base: Path) -> dict:
    """``data`` with each ``[vessel]``/``[model]`` ``file`` read in (relative to ``base``)."""
    data = dict(data)
    for name in ("vessel", "model"):
        if isinstance(data.get(name), dict) and "file" in data[name]:
            data[name] = vessel_of_table(data[name], name, base)[0]
    return data


def model_of(table: dict, plant, guidance):
    """The controllers' model: ``[model]``, else the plant; for an MMG ship (whose laws
    need CyberShip II's form) a 3-DOF ``[model]``, else its linear model at the guidance
    speed (:func:`~usvjax.vessels.mmg_hull.linear_model`).

    Args:
        table: the ``[model]`` table ({} when left out).
        plant: the ``[vessel]``'s vessel.
        guidance: the scenario's guidance specs, or None.
    """
    if table or not isinstance(plant, MMGShip):
        model = vessel_or(table, "model", default=plant)
        if isinstance(model, MMGShip):
            raise ValueError("[model] must be a 3-DOF model (family '3dof'): the controllers' "
                             "laws take a model of CyberShip II's form")  # fmt: skip
        return model
    if guidance is None:
        raise ValueError("[vessel] family = 'mmg' with C1-C4 needs a 3-DOF [model] for "
                         "their laws (with [guidance], the ship's linear model at the "
                         "guidance speed is the default)")  # fmt: skip
    return linear_model(plant, guidance[0].speed)
