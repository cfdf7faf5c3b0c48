"""Gains as unconstrained variables: log (or log-box) maps, bounds, frozen subsets."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.controllers import Controller, get_controller

__all__ = ["GainSpace", "default_tuned"]


def default_tuned(controller) -> tuple[str, ...]:
    """The gains a controller declares tuned by default (:attr:`Controller.tunable`).

    Args:
        controller: a Controller or a registered name.
    """
    return tuple(get_controller(controller).tunable)


@dataclass(frozen=True)
class GainSpace:
    """Maps a flat unconstrained vector ``theta`` to a controller's gain pytree.

    Each tuned gain g (a scalar or a per-axis 3-vector) is positive: ``g = exp(theta)``,
    or with box bounds ``(lo, hi)``: ``g = exp(log lo + (log hi - log lo) sigmoid(theta))``.
    A gain the controller declares signed (``Controller.signed_fields``, e.g. C4's
    (n, 12) RBF centres) is tuned as itself, ``g = theta``, element by element.
    Gains not in ``tuned`` keep their value in ``base``. The defaults come from the
    controller's declaration: ``tuned`` from ``Controller.tunable``; bounds must lie
    inside ``Controller.ranges``; ``Controller.config_fields`` are never tuned.

    >>> from tuning.space import GainSpace
    >>> space = GainSpace.create("C4")
    >>> gains = space.to_gains(space.initial())
    >>> round(float(gains.Kv[0]), 9)
    100.0
    """

    controller: Controller
    base: object
    tuned: tuple[str, ...]
    bounds: dict = field(default_factory=dict)

    @classmethod
    def create(cls, controller, tuned=None, bounds=None, base=None) -> GainSpace:
        controller = get_controller(controller)
        base = controller.default_gains() if base is None else controller.validate_gains(base)
        tuned = tuple(controller.tunable if tuned is None else tuned)
        bounds = dict(bounds or {})
        fields = base._fields
        if not tuned:
            raise ValueError("nothing to tune: give at least one gain name")
        unknown = [n for n in (*tuned, *bounds) if n not in fields]
        if unknown:
            raise ValueError(
                f"unknown gain name(s) {unknown} for {controller.name}; "
                f"its gains are {list(fields)}"
            )
        config = [n for n in tuned if n in controller.config_fields]
        if config:
            raise ValueError(
                f"{config} of {controller.name} are configuration, not gains; they are not tuned"
            )
        signed = [n for n in bounds if n in controller.signed_fields]
        if signed:
            raise ValueError(f"{signed} of {controller.name} are signed gains; they take no bounds")
        for name in tuned:
            value = np.asarray(getattr(base, name))
            if name in controller.signed_fields:
                continue
            if value.ndim > 1:
                raise ValueError(f"gain {name} is not a scalar or per-axis vector")
            if np.any(value <= 0):
                raise ValueError(f"gain {name} = {value} must be positive to be tuned in log space")
        for name, b in bounds.items():
            lo, hi = (float(x) for x in b)
            if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
                raise ValueError(f"bounds of {name} must satisfy 0 < lo < hi, got {b!r}")
            valid_lo, valid_hi = controller.ranges.get(name, (-math.inf, math.inf))
            if lo < valid_lo or hi > valid_hi:
                raise ValueError(
                    f"bounds of {name} ({lo}, {hi}) leave its valid range ({valid_lo}, {valid_hi})"
                )
            value = np.asarray(getattr(base, name))
            if np.any(value <= lo) or np.any(value >= hi):
                raise ValueError(f"initial {name} = {value} lies outside its bounds ({lo}, {hi})")
        return cls(controller, base, tuned, bounds)

    def _sizes(self):
        return [int(np.size(getattr(self.base, n))) for n in self.tuned]

    @property
    def size(self) -> int:
        return sum(self._sizes())

    def labels(self) -> list[str]:
        out = []
        for name, size in zip(self.tuned, self._sizes(), strict=True):
            if name in self.controller.signed_fields:
                shape = np.shape(getattr(self.base, name))
                out += [f"{name}{list(i)}" for i in np.ndindex(*shape)]
            else:
                axes = ("x", "y", "psi")[:size]
                out += [name] if size == 1 else [f"{name}[{a}]" for a in axes]
        return out

    def _to_theta(self, name, value):
        if name in self.controller.signed_fields:
            return value
        if name in self.bounds:
            lo, hi = (math.log(x) for x in self.bounds[name])
            z = (jnp.log(value) - lo) / (hi - lo)
            return jnp.log(z) - jnp.log1p(-z)
        return jnp.log(value)

    def _from_theta(self, name, theta):
        if name in self.controller.signed_fields:
            return theta
        if name in self.bounds:
            lo, hi = (math.log(x) for x in self.bounds[name])
            return jnp.exp(lo + (hi - lo) * jax.nn.sigmoid(theta))
        return jnp.exp(theta)

    def to_vector(self, gains) -> jnp.ndarray:
        parts = [jnp.ravel(self._to_theta(n, jnp.asarray(getattr(gains, n)))) for n in self.tuned]
        return jnp.concatenate(parts)

    def initial(self) -> jnp.ndarray:
        return self.to_vector(self.base)

    def to_gains(self, theta):
        updates, i = {}, 0
        for name, size in zip(self.tuned, self._sizes(), strict=True):
            shape = np.shape(getattr(self.base, name))
            updates[name] = self._from_theta(name, theta[i : i + size]).reshape(shape)
            i += size
        return self.base._replace(**updates)

    def to_json(self, theta) -> dict:
        """The full gain set as plain numbers (loadable by ``usvjax reproduce --gains``).

        Configuration fields are written too: a run tuned with another RBF input map or
        other centres reloads as it was tuned.
        """
        gains = self.to_gains(jnp.asarray(theta))
        return {name: np.asarray(getattr(gains, name)).tolist() for name in gains._fields}
