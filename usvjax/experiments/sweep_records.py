"""What a sweep records per sample: the drawn scenario and every controller's metrics.

One flat ``{name: array}`` per chunk (``sweep_store``), the sample on the leading axis:
``index``, the initial state, every plant coefficient, the drawn d_m / d_s scales and
phases, with a sea (:mod:`usvjax.elements.sea_variation`) its parts (``sea_state``, ``hs``,
``tp``, ``current``, ``noise_level``), then ``<controller>.<metric>``.
"""

from __future__ import annotations

import numpy as np

from usvjax.elements.sea_variation import sea_state_of
from usvjax.vessels.hull import VesselParams

__all__ = ["METRIC_FIELDS", "SAMPLED_DIST_FIELDS", "record_fields", "flatten_samples"]

METRIC_FIELDS = ("miac", "mean_abs_tau", "max_abs_e", "diverged", "t_diverged",
                 "saturated_fraction")  # fmt: skip
#: The disturbance fields the variation model always draws.
SAMPLED_DIST_FIELDS = ("dm_scale", "ds_scale", "ds_phase")


def _sea_fields(sea) -> list[str]:
    if sea is None:
        return []
    fields = ["sea_state", "hs", "tp"] if sea.has_waves else []
    fields += ["current"] if sea.has_current else []
    return fields + (["noise_level"] if sea.has_noise else [])


def record_fields(cfg) -> list[str]:
    """The record's names for the sweep ``cfg`` (a :class:`~usvjax.experiments.sweep.SweepConfig`).

    Args:
        cfg: the validated sweep.
    """
    fields = ["index", "eta0", "eta_dot0"]
    fields += [f"plant.{n}" for n in VesselParams._fields]
    fields += [f"dist.{n}" for n in SAMPLED_DIST_FIELDS]
    fields += _sea_fields(cfg.variation.sea)
    return fields + [f"{c}.{f}" for c in cfg.controllers for f in METRIC_FIELDS]


def flatten_samples(s, sea) -> dict[str, np.ndarray]:
    """The drawn part of a record (:class:`~usvjax.experiments.variation.Samples` as numpy).

    Args:
        s: the samples.
        sea: the sweep's :class:`~usvjax.elements.sea_variation.SeaVariation`, or None.
    """
    flat = {"index": np.asarray(s.index), "eta0": np.asarray(s.eta0),
            "eta_dot0": np.asarray(s.eta_dot0)}  # fmt: skip
    for name in VesselParams._fields:
        flat[f"plant.{name}"] = np.asarray(getattr(s.plant, name))
    for name in SAMPLED_DIST_FIELDS:
        flat[f"dist.{name}"] = np.asarray(getattr(s.dist, name))
    names = _sea_fields(sea)
    if "sea_state" in names:
        state = np.asarray(sea_state_of(sea, s.index))
        table = np.asarray(sea.sea_states, dtype=float)
        flat["sea_state"], flat["hs"], flat["tp"] = state, table[state, 0], table[state, 1]
    if "current" in names:
        flat["current"] = np.asarray(s.dist.current)
    if "noise_level" in names:
        # the level itself: the drawn standard deviations over those at level 1
        base = np.concatenate([sea.eta_std, sea.eta_dot_std])
        drawn = np.concatenate([np.asarray(s.dist.noise.eta_std),
                                np.asarray(s.dist.noise.eta_dot_std)], axis=1)  # fmt: skip
        j = int(np.argmax(base))
        flat["noise_level"] = drawn[:, j] / base[j]
    return flat
