"""Fixed propellers whose thrust depends on the advance ratio, K_T(J), as in MMG.

Propeller i at body position (x_i, y_i), its shaft along the body angle a_i, meets the
water at the axial speed of that point, ``u_a,i = (u - r y_i) cos a_i + (v + r x_i) sin a_i``
(the hull's velocity through the water), slowed by the wake, ``u_P = (1 - w_P) u_a``. At
shaft speed n [rps] its effective thrust is (Yasukawa & Yoshimura 2015, eqs. (11)-(13),
written without dividing by n, as :mod:`usvjax.vessels.mmg` does)::

    T(n) = (1 - t_P) rho D^2 (k_0 (n D)^2 + k_1 (n D) u_P + k_2 u_P^2)    n >= 0
    T(n) = -(1 - t_P) rho D^4 k_astern n^2                                n < 0

``K_T = k_0 + k_1 J + k_2 J^2`` with ``J = u_P / (n D)``. At the bollard (u_P = 0) this is
PythonVehicleSimulator's static curve (``k_pos n|n|`` ahead, ``k_neg n|n|`` astern); under
way K_T falls with J, so the thrust a propeller can give ahead falls with the speed: the
Otter-sized example of the guide (D = 0.195 m, KVLCC2's K_T) gives half its bollard
thrust at 1.5 m/s.

The element is a command element that reads the hull (``reads_hull``,
:class:`~usvjax.elements.CommandElement`): the command is allocated as by
:mod:`usvjax.elements.allocation` (``T_d = B^+ tau``, the configuration matrix of fixed
thrusters), each thrust is clipped to what its shaft limits give at the present inflow,
``[T(n_min), max(T(n_max), 0)]`` (the astern branch reaches every thrust from T(n_min)
to 0, the ahead branch every one from its minimum, below zero, to T(n_max)), and the
hull gets ``B clip(T_d)``. Two propellers on
parallel shafts give no sway force (underactuated; trajectory tracking refuses them,
:func:`~usvjax.elements.allocation.check_tracking`). :func:`shaft_speed` gives the n
that delivers a thrust.

Scenario table ``[actuators.kt_propellers]``: ``x``, ``y`` [m] (lists, one per
propeller), ``angle_deg`` (zeros), ``diameter`` [m], ``kt`` ([k_0, k_1, k_2]),
``k_astern`` (k_0 / 2, MMG's first guess), ``wake`` (w_P, 0), ``thrust_deduction``
(t_P, 0), ``n_max`` [rps], ``n_min`` [rps] (-n_max), ``rho`` [kg/m^3] (1025). The
wake fraction is a constant (MMG's drift correction of w_P is the MMG vessel's own).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax.numpy as jnp

from usvjax.elements.allocation import demanded_thrusts, force_of, shortfall_of, thrusters
from usvjax.elements.base import ElementContext, ElementKind
from usvjax.validation import real
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.mmg_actuators import shaft_speed_for

__all__ = ["KTPropellers", "kt_propellers", "thrust", "thrust_limits", "shaft_speed",
           "KT_PROPELLERS"]  # fmt: skip


class KTPropellers(NamedTuple):
    """Fixed propellers with K_T(J) (module docstring); every number a leaf.

    Attributes:
        B, B_pinv: (3, r) configuration matrix and its pseudo-inverse (as
            :class:`~usvjax.elements.allocation.Thrusters`).
        x, y: (r,) positions [m]; angle: (r,) shaft angles [rad].
        diameter: D [m]; kt: (3,) k_0, k_1, k_2; k_astern: the astern thrust constant.
        wake, thrust_deduction: w_P, t_P.
        n_max, n_min: shaft speed limits [rps] (n_min < 0 < n_max).
        rho: water density [kg/m^3].
    """

    B: jnp.ndarray
    B_pinv: jnp.ndarray
    x: jnp.ndarray
    y: jnp.ndarray
    angle: jnp.ndarray
    diameter: jnp.ndarray
    kt: jnp.ndarray
    k_astern: jnp.ndarray
    wake: jnp.ndarray
    thrust_deduction: jnp.ndarray
    n_max: jnp.ndarray
    n_min: jnp.ndarray
    rho: jnp.ndarray
    reads_hull = True

    @property
    def sway(self) -> bool:
        """Whether the layout gives a sway force (read outside the trace)."""
        return bool(jnp.any(jnp.abs(self.B[1]) > 1e-12))

    def inflow(self, V, i):
        """``u_P`` of propeller ``i`` at the hull's body velocity ``V`` through the water."""
        V = as_vec3(V)
        c, s = jnp.cos(self.angle[i]), jnp.sin(self.angle[i])
        axial = (V.u - V.r * self.y[i]) * c + (V.v + V.r * self.x[i]) * s
        return (1 - self.wake) * axial

    def allocate(self, tau, V):
        """``(demanded, delivered)`` thrusts per propeller for the command ``tau``."""
        demanded = demanded_thrusts(self.B_pinv, tau)
        delivered = [jnp.clip(t_d, *thrust_limits(self, self.inflow(V, i)))
                     for i, t_d in enumerate(demanded)]  # fmt: skip
        return demanded, delivered

    def deliver(self, tau, V) -> Vec3:
        """The force the clipped thrusts give (module docstring)."""
        return force_of(self.B, self.allocate(tau, V)[1])

    def shortfall(self, tau, V) -> Vec3:
        """Per axis 1 where the clipped thrusts give less than ``tau``, else 0 (to rounding)."""
        return shortfall_of(tau, self.deliver(tau, V))


def thrust(p: KTPropellers, n, u_P):
    """T(n) of the module docstring at the wake-corrected inflow ``u_P`` [m/s].

    Args:
        p: the propellers.
        n: the shaft speed [rps].
        u_P: ``(1 - w_P) u_a``.
    """
    nD = n * p.diameter
    k0, k1, k2 = p.kt[0], p.kt[1], p.kt[2]
    ahead = k0 * nD**2 + k1 * nD * u_P + k2 * u_P**2
    astern = -p.k_astern * nD**2
    return (1 - p.thrust_deduction) * p.rho * p.diameter**2 * jnp.where(n >= 0, ahead, astern)


def thrust_limits(p: KTPropellers, u_P):
    """``(T(n_min), max(T(n_max), 0))``: the thrusts a propeller can give at the inflow
    ``u_P`` (where K_T(J) at n_max is negative, an inflow too fast for the shaft, the
    most it gives is the astern branch's zero at n = 0).

    Args:
        p: the propellers.
        u_P: ``(1 - w_P) u_a``.
    """
    return thrust(p, p.n_min, u_P), jnp.maximum(thrust(p, p.n_max, u_P), 0.0)


def shaft_speed(p: KTPropellers, T, u_P):
    """The shaft speed n [rps] at which a propeller gives the thrust ``T`` (within its
    limits) at the inflow ``u_P``: the larger root of the ahead quadratic where
    ``T >= T(0)``, else the astern branch.

    Args:
        p: the propellers.
        T: the effective thrust [N].
        u_P: ``(1 - w_P) u_a``.
    """
    return shaft_speed_for(T, u_P, p.diameter, (p.kt[0], p.kt[1], p.kt[2]), p.k_astern,
                           p.thrust_deduction, p.rho)  # fmt: skip


def kt_propellers(x, y, diameter, kt, n_max, *, angle_deg=None, k_astern=None, wake=0.0,
                  thrust_deduction=0.0, n_min=None, rho=1025.0,
                  where="kt_propellers") -> KTPropellers:  # fmt: skip
    """Validated propellers (module docstring); ``where`` names the errors' source.

    Args:
        x, y: positions [m], one per propeller (at least two).
        diameter: D [m].
        kt: [k_0, k_1, k_2] (k_0 > 0).
        n_max: the largest shaft speed ahead [rps], > 0.
        angle_deg: shaft angles [deg] (zeros).
        k_astern: the astern thrust constant (k_0 / 2).
        wake: w_P in [0, 1).
        thrust_deduction: t_P in [0, 1).
        n_min: the largest shaft speed astern [rps], < 0 (-n_max).
        rho: water density [kg/m^3].
    """
    if not isinstance(x, (list, tuple)) or not isinstance(y, (list, tuple)) or len(x) != len(y):
        raise ValueError(f"{where} x and y must be lists of one position per propeller, "
                         f"got {x!r} and {y!r}")  # fmt: skip
    angles = [0.0] * len(x) if angle_deg is None else angle_deg
    if not isinstance(angles, (list, tuple)) or len(angles) != len(x):
        raise ValueError(f"{where} angle_deg must be a list of {len(x)} angles, got {angles!r}")
    layout = [(real(xi, f"{where} x"), real(yi, f"{where} y"), math.radians(real(a, f"{where} "
               "angle_deg")), 1.0) for xi, yi, a in zip(x, y, angles, strict=True)]  # fmt: skip
    frame = thrusters(layout)  # B, B^+ and the layout's checks
    if not isinstance(kt, (list, tuple)) or len(kt) != 3:
        raise ValueError(f"{where} kt must be [k_0, k_1, k_2], got {kt!r}")
    k = [real(v, f"{where} kt") for v in kt]
    if k[0] <= 0:
        raise ValueError(f"{where} kt's k_0 must be > 0 (the bollard thrust), got {k[0]}")
    n_max = real(n_max, f"{where} n_max", positive=True, maximum=1e4)
    n_min = -n_max if n_min is None else real(n_min, f"{where} n_min", maximum=0.0)
    if n_min >= 0:
        raise ValueError(f"{where} n_min must be < 0 (astern), got {n_min}")
    k_astern = k[0] / 2 if k_astern is None else real(k_astern, f"{where} k_astern",
                                                      positive=True)  # fmt: skip
    f = jnp.asarray
    return KTPropellers(
        frame.B, frame.B_pinv, f([p[0] for p in layout]), f([p[1] for p in layout]),
        f([p[2] for p in layout]), f(real(diameter, f"{where} diameter", positive=True,
                                          maximum=20.0)), f(k), f(k_astern),
        f(real(wake, f"{where} wake", nonnegative=True, maximum=0.99)),
        f(real(thrust_deduction, f"{where} thrust_deduction", nonnegative=True, maximum=0.99)),
        f(n_max), f(n_min), f(real(rho, f"{where} rho", positive=True, maximum=2000.0)),
    )  # fmt: skip


def _build(table: dict, context: ElementContext) -> KTPropellers:
    where = "[actuators.kt_propellers]"
    for key in ("x", "y", "diameter", "kt", "n_max"):
        if key not in table:
            raise ValueError(f"{where} needs {key}")
    return kt_propellers(table["x"], table["y"], table["diameter"], table["kt"],
                         table["n_max"], where=where,
                         **{k: table[k] for k in ("angle_deg", "k_astern", "wake",
                                                  "thrust_deduction", "n_min", "rho")
                            if k in table})  # fmt: skip


KT_PROPELLERS = ElementKind(
    name="kt_propellers",
    keys=frozenset(
        {
            "x",
            "y",
            "angle_deg",
            "diameter",
            "kt",
            "k_astern",
            "wake",
            "thrust_deduction",
            "n_max",
            "n_min",
            "rho",
        }
    ),  # fmt: skip
    build=_build,
    summary="fixed propellers with K_T(J), wake fraction and thrust deduction (MMG): the "
    "command allocated to them, each thrust limited by its shaft speed at the inflow",
    keys_doc={
        "x": "positions along the hull [m], a list, one per propeller (at least two)",
        "y": "positions athwartships [m], a list (starboard positive)",
        "angle_deg": "shaft angles [deg], a list (zeros)",
        "diameter": "propeller diameter D [m], in (0, 20]",
        "kt": "[k_0, k_1, k_2] of K_T(J) = k_0 + k_1 J + k_2 J^2, k_0 > 0",
        "k_astern": "astern thrust constant, T = -(1 - t_P) rho D^4 k_astern n^2 (k_0 / 2)",
        "wake": "wake fraction w_P, in [0, 0.99] (0)",
        "thrust_deduction": "thrust deduction t_P, in [0, 0.99] (0)",
        "n_max": "largest shaft speed ahead [rps], > 0",
        "n_min": "largest shaft speed astern [rps], < 0 (-n_max)",
        "rho": "water density [kg/m^3], in (0, 2000] (1025)",
    },
    section="actuators",
)
