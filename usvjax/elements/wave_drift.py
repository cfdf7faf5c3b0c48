"""The mean second-order wave drift force of the sea's JONSWAP components.

The first-order force (:mod:`usvjax.elements.waves`) oscillates at the wave frequencies
and averages to zero; the sea's steady push comes from the second-order pressure, whose
mean over a wave period is the drift force (Faltinsen 1990, ch. 5; Fossen 2021, ch. 10).
For a regular wave of amplitude ``a`` meeting a wall-sided hull, the mean force per unit
length of waterline follows from the momentum flux of the reflected wave (Maruo's
relation, Faltinsen 1990 ch. 5)::

    F' = (1/2) rho g (R a)^2

``R`` is the reflection coefficient: 1 for waves short against the hull (full
reflection, the upper bound), towards 0 for waves much longer than it, which pass the
hull by. Give it as a number, or give the hull's draft T and take a wall-sided hull's
``R(k T)`` from Ursell's (1947) exact result for a fixed vertical barrier of draft T in
deep water, per component of wavenumber ``k_i = w_i^2 / g``::

    R(kT) = pi I_1(kT) / sqrt(pi^2 I_1(kT)^2 + K_1(kT)^2)     (~ (pi/2) (kT)^2 for small kT)

(I_1, K_1 the modified Bessel functions; K_1 by Abramowitz & Stegun 9.8.7-9.8.8, within
2.2e-7 relative). Small hulls in long waves reflect little: at model scale and in the
Otter's seas R is a few per cent. The force points the way the waves travel, ``beta_w``.
The hull is taken as its waterplane rectangle ``L x B``, whose width facing the waves at
the relative angle ``beta_w - psi`` is::

    D(psi) = B |cos(beta_w - psi)| + L |sin(beta_w - psi)|

and, the rectangle being symmetric, the mean force acts through its centre (no moment).
An irregular sea is a sum of components ``a_i`` (:func:`~usvjax.elements.waves.realise`);
in Newman's approximation the mean of the drift is the sum of the components' means::

    tau_drift = (1/2) rho g D(psi) sum_i R_i^2 a_i^2 (cos beta_w, sin beta_w, 0)   (earth)

and ``sum_i a_i^2 / 2 ~ H_s^2 / 16``, so with one R, ``|tau_drift| ~ rho g R^2 D H_s^2 / 16``.
The slowly varying part (the difference-frequency terms of the full quadratic transfer
function) is not modelled. The element reads the frequencies and amplitudes of the
rollout's sea, so a sweep that varies the sea varies the drift with it; it needs
``[environment.waves]``.

Scenario table ``[environment.wave_drift]``: ``reflection`` (R in [0, 1]) or ``draft``
[m] (Ursell's R(kT)), exactly one; ``length`` and ``beam`` [m] (default: the preset
hull's, :data:`HULL_SIZES`), ``rho`` [kg/m^3] (default 1025, sea water).
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.special

from usvjax.elements.base import ElementContext, ElementKind, PlantInputs
from usvjax.elements.waves import G
from usvjax.validation import real
from usvjax.vec3 import Vec3

__all__ = [
    "HULL_SIZES", "WaveDrift", "wave_drift", "drift_force", "ursell_reflection", "bessel_k1e",
    "WAVE_DRIFT",
]  # fmt: skip

#: Waterline length and beam [m] of the presets: CyberShip II (Skjetne, Fossen and
#: Kokotovic 2004), the Otter USV (Fossen 2021).
HULL_SIZES = {"cybership2": (1.255, 0.29), "paper_table1": (1.255, 0.29), "otter": (2.0, 1.08)}


class WaveDrift(NamedTuple):
    """The drift element's settings (leaves: batchable, differentiable).

    Attributes:
        reflection: the reflection coefficient R in [0, 1], or None (``draft`` gives it).
        length, beam: the waterplane rectangle's sides [m].
        rho: the water's density [kg/m^3].
        draft: None, or the hull's draft T [m]: R per component by Ursell's R(kT).
    """

    reflection: jnp.ndarray | None
    length: jnp.ndarray
    beam: jnp.ndarray
    rho: jnp.ndarray
    draft: jnp.ndarray | None = None

    needs = ("waves",)

    def earth_force(self, x: PlantInputs) -> Vec3:
        """``tau_drift`` of the module docstring at the hull's heading."""
        if x.dist.waves is None:
            raise ValueError("wave_drift needs the sea ([environment.waves] or waves=...)")
        heading = x.ctx.heading(x.ref.eta_d.psi + x.e.psi)
        waves = x.dist.waves
        return drift_force(self, waves.amplitude, waves.direction, heading.c, heading.s,
                           waves.omega)  # fmt: skip


def bessel_k1e(x):
    """``K_1(x) e^x`` for x > 0 (Abramowitz & Stegun 9.8.7 below 2, 9.8.8 above)."""
    small = jnp.minimum(x, 2.0)
    h = (small / 2) ** 2
    poly = 1 + h * (0.15443144 + h * (-0.67278579 + h * (-0.18156897 + h * (
        -0.01919402 + h * (-0.00110404 + h * -0.00004686)))))  # fmt: skip
    k1_small = (small * jnp.log(small / 2) * jax.scipy.special.i1(small) + poly) / small
    large = jnp.maximum(x, 2.0)
    z = 2 / large
    k1e_large = (1.25331414 + z * (0.23498619 + z * (-0.03655620 + z * (0.01504268 + z * (
        -0.00780353 + z * (0.00325614 + z * -0.00068245)))))) / jnp.sqrt(large)  # fmt: skip
    return jnp.where(x <= 2.0, k1_small * jnp.exp(small), k1e_large)


def ursell_reflection(kt):
    """Ursell's reflection coefficient of a vertical barrier of draft T, at ``kt = k T``
    (module docstring); scaled Bessel functions, so no overflow at large ``kt``."""
    ratio = bessel_k1e(kt) / jax.scipy.special.i1e(kt) * jnp.exp(-2 * kt)  # K_1 / I_1
    return jnp.pi / jnp.sqrt(jnp.pi**2 + ratio**2)


def drift_force(drift: WaveDrift, amplitude, direction, cos_psi, sin_psi, omega=None) -> Vec3:
    """``tau_drift`` (module docstring), earth frame.

    Args:
        drift: the element's settings.
        amplitude: (n,) the sea's component amplitudes a_i [m].
        direction: (2,) ``(cos beta_w, sin beta_w)``.
        cos_psi, sin_psi: the hull's heading.
        omega: (n,) the components' frequencies [rad/s] (needed with a ``draft``).
    """
    cos_rel = direction[0] * cos_psi + direction[1] * sin_psi  # cos(beta_w - psi)
    sin_rel = direction[1] * cos_psi - direction[0] * sin_psi
    width = drift.beam * jnp.abs(cos_rel) + drift.length * jnp.abs(sin_rel)
    if drift.draft is None:
        energy = drift.reflection**2 * jnp.sum(amplitude**2)
    else:
        reflection = ursell_reflection(omega**2 / G * drift.draft)
        energy = jnp.sum((reflection * amplitude) ** 2)
    f = 0.5 * drift.rho * G * width * energy
    return Vec3(f * direction[0], f * direction[1], jnp.zeros_like(f))


def wave_drift(
    reflection=None, length=1.255, beam=0.29, rho=1025.0, draft=None, where="wave_drift"
) -> WaveDrift:
    """The drift element, every setting checked: the one rule of the Python API and of
    the scenario table.

    Args:
        reflection: R in [0, 1]; or None with a ``draft``.
        length, beam: the hull's waterline length and beam [m] (CyberShip II's).
        rho: the water's density [kg/m^3].
        draft: the hull's draft T [m] for Ursell's R(kT); or None with a ``reflection``.
        where: how the messages name the settings.
    """
    if (reflection is None) == (draft is None):
        raise ValueError(f"{where} needs reflection (R in [0, 1]) or draft [m] (Ursell's "
                         "R(kT)), one of them")  # fmt: skip
    return WaveDrift(
        None if reflection is None else jnp.asarray(
            real(reflection, f"{where} reflection", nonnegative=True, maximum=1.0)),
        jnp.asarray(real(length, f"{where} length", positive=True, maximum=500.0)),
        jnp.asarray(real(beam, f"{where} beam", positive=True, maximum=100.0)),
        jnp.asarray(real(rho, f"{where} rho", positive=True, maximum=2000.0)),
        None if draft is None else jnp.asarray(
            real(draft, f"{where} draft", positive=True, maximum=50.0)),
    )  # fmt: skip


def _build(table: dict, context: ElementContext) -> WaveDrift:
    where = "[environment.wave_drift]"
    if context.waves is None:
        raise ValueError(f"{where} needs [environment.waves] (the sea whose drift it is)")
    if context.preset not in HULL_SIZES and not {"length", "beam"} <= set(table):
        raise ValueError(f"{where} needs length and beam [m] for the vessel preset "
                         f"{context.preset!r}")  # fmt: skip
    length, beam = HULL_SIZES.get(context.preset, (None, None))
    return wave_drift(table.get("reflection"), table.get("length", length),
                      table.get("beam", beam), table.get("rho", 1025.0), table.get("draft"),
                      where)  # fmt: skip


#: The registered kind (``[project.entry-points."usvjax.elements"]`` in pyproject.toml).
WAVE_DRIFT = ElementKind(
    name="wave_drift",
    keys=frozenset({"reflection", "draft", "length", "beam", "rho"}),
    build=_build,
    summary="mean second-order wave drift of the sea's components (Faltinsen 1990 ch. 5); "
    "needs [environment.waves]",
    keys_doc={
        "reflection": "reflection coefficient R, in [0, 1] (or draft)",
        "draft": "the hull's draft T [m], in (0, 50]: R per component by Ursell's R(kT) "
        "(or reflection)",
        "length": "waterline length [m], in (0, 500] (the preset's)",
        "beam": "beam [m], in (0, 100] (the preset's)",
        "rho": "water density [kg/m^3], in (0, 2000] (1025)",
    },
)
