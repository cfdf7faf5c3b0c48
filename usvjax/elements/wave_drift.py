"""The mean second-order wave drift force of the sea's JONSWAP components.

The first-order force (:mod:`usvjax.waves`) oscillates at the wave frequencies and
averages to zero; the sea's steady push comes from the second-order pressure, whose
mean over a wave period is the drift force (Faltinsen 1990, ch. 5; Fossen 2021, ch. 10).
For a regular wave of amplitude ``a`` meeting a wall-sided hull, the mean force per unit
length of waterline follows from the momentum flux of the reflected wave (Maruo's
relation, Faltinsen 1990 ch. 5)::

    F' = (1/2) rho g (R a)^2

``R`` is the reflection coefficient: 1 for waves short against the hull (full reflection,
the upper bound), towards 0 for waves much longer than it, which pass the hull by. The
force points the way the waves travel, ``beta_w``. The hull is taken as its waterplane
rectangle ``L x B``, whose width facing the waves at the relative angle
``beta_w - psi`` is

    D(psi) = B |cos(beta_w - psi)| + L |sin(beta_w - psi)|

and, the rectangle being symmetric, the mean force acts through its centre (no moment).
An irregular sea is a sum of components ``a_i`` (:func:`~usvjax.waves.realise`); in
Newman's approximation the mean of the drift is the sum of the components' means::

    tau_drift = (1/2) rho g R^2 D(psi) sum_i a_i^2 (cos beta_w, sin beta_w, 0)   (earth)

and ``sum_i a_i^2 / 2 ~ H_s^2 / 16``, so ``|tau_drift| ~ rho g R^2 D H_s^2 / 16``. The slowly
varying part (the difference-frequency terms of the full quadratic transfer function)
is not modelled. The element reads the amplitudes of the rollout's sea, so a sweep that
varies the sea varies the drift with it; it needs ``[environment.waves]``.

Scenario table ``[environment.wave_drift]``: ``reflection`` (R, default 1), ``length`` and
``beam`` [m] (default: the preset hull's, :data:`HULL_SIZES`), ``rho`` [kg/m^3]
(default 1025, sea water).
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp

from usvjax.elements.base import ElementContext, ElementKind, PlantInputs
from usvjax.validation import real
from usvjax.vec3 import Vec3
from usvjax.waves import G

__all__ = ["HULL_SIZES", "WaveDrift", "wave_drift", "drift_force", "WAVE_DRIFT"]

#: Waterline length and beam [m] of the presets: CyberShip II (Skjetne, Fossen and
#: Kokotovic 2004), the Otter USV (Fossen 2021).
HULL_SIZES = {"cybership2": (1.255, 0.29), "paper_table1": (1.255, 0.29), "otter": (2.0, 1.08)}


class WaveDrift(NamedTuple):
    """The drift element's settings (leaves: batchable, differentiable).

    Attributes:
        reflection: the reflection coefficient R, in [0, 1].
        length, beam: the waterplane rectangle's sides [m].
        rho: the water's density [kg/m^3].
    """

    reflection: jnp.ndarray
    length: jnp.ndarray
    beam: jnp.ndarray
    rho: jnp.ndarray

    needs = ("waves",)

    def earth_force(self, x: PlantInputs) -> Vec3:
        """``tau_drift`` of the module docstring at the hull's heading."""
        if x.dist.waves is None:
            raise ValueError("wave_drift needs the sea ([environment.waves] or waves=...)")
        heading = x.ctx.heading(x.ref.eta_d.psi + x.e.psi)
        return drift_force(self, x.dist.waves.amplitude, x.dist.waves.direction, heading.c,
                           heading.s)  # fmt: skip


def drift_force(drift: WaveDrift, amplitude, direction, cos_psi, sin_psi) -> Vec3:
    """``tau_drift`` (module docstring), earth frame.

    Args:
        drift: the element's settings.
        amplitude: (n,) the sea's component amplitudes a_i [m].
        direction: (2,) ``(cos beta_w, sin beta_w)``.
        cos_psi, sin_psi: the hull's heading.
    """
    cos_rel = direction[0] * cos_psi + direction[1] * sin_psi  # cos(beta_w - psi)
    sin_rel = direction[1] * cos_psi - direction[0] * sin_psi
    width = drift.beam * jnp.abs(cos_rel) + drift.length * jnp.abs(sin_rel)
    f = 0.5 * drift.rho * G * drift.reflection**2 * width * jnp.sum(amplitude**2)
    return Vec3(f * direction[0], f * direction[1], jnp.zeros_like(f))


def wave_drift(
    reflection=1.0, length=1.255, beam=0.29, rho=1025.0, where="wave_drift"
) -> WaveDrift:
    """The drift element, every setting checked: the one rule of the Python API and of
    the scenario table.

    Args:
        reflection: R in [0, 1].
        length, beam: the hull's waterline length and beam [m] (CyberShip II's).
        rho: the water's density [kg/m^3].
        where: how the messages name the settings.
    """
    return WaveDrift(
        jnp.asarray(real(reflection, f"{where} reflection", nonnegative=True, maximum=1.0)),
        jnp.asarray(real(length, f"{where} length", positive=True, maximum=500.0)),
        jnp.asarray(real(beam, f"{where} beam", positive=True, maximum=100.0)),
        jnp.asarray(real(rho, f"{where} rho", positive=True, maximum=2000.0)),
    )


def _build(table: dict, context: ElementContext) -> WaveDrift:
    where = "[environment.wave_drift]"
    if context.waves is None:
        raise ValueError(f"{where} needs [environment.waves] (the sea whose drift it is)")
    if context.preset not in HULL_SIZES and not {"length", "beam"} <= set(table):
        raise ValueError(f"{where} needs length and beam [m] for the vessel preset "
                         f"{context.preset!r}")  # fmt: skip
    length, beam = HULL_SIZES.get(context.preset, (None, None))
    return wave_drift(table.get("reflection", 1.0), table.get("length", length),
                      table.get("beam", beam), table.get("rho", 1025.0), where)  # fmt: skip


#: The registered kind (``[project.entry-points."usvjax.elements"]`` in pyproject.toml).
WAVE_DRIFT = ElementKind(
    name="wave_drift",
    keys=frozenset({"reflection", "length", "beam", "rho"}),
    build=_build,
    summary="mean second-order wave drift of the sea's components (Faltinsen 1990 ch. 5)",
)
