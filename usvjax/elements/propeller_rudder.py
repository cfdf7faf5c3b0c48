"""One propeller and a rudder behind it, as the MMG standard model has them (Yasukawa and
Yoshimura 2015), as a command element of the closed loop.

The controller commands a surge force and a yaw moment; the element finds the shaft
speed n [rps] and the rudder angle delta [rad] that give them at the hull's present
velocity through the water, each within its limits, and the hull gets what the propeller
and rudder give there (:func:`usvjax.vessels.mmg_actuators.propeller_rudder`, the
arithmetic of :mod:`usvjax.vessels.mmg`)::

    X = X_P(n) + X_R(n, delta),   Y = Y_R(n, delta),   N = N_R(n, delta)

with ``N_R = -(x_R + a_H x_H) F_N cos(delta)`` and ``F_N = K U_R^2 sin(delta - g)``,
``g = atan2(v_R, u_R)`` the inflow's angle, ``K = (1/2) rho A_R f_alpha``. The yaw moment
``N_c`` asks for ``F_N cos(delta) = c = -N_c / (x_R + a_H x_H)``, and ``sin(delta - g)
cos(delta) = (sin(2 delta - g) - sin(g)) / 2``, so::

    delta = (asin(2 c / (K U_R^2) + sin(g)) + g) / 2      (the small-angle root)

clipped to ``[-delta_max, delta_max]`` (the asin's argument to ``[-1, 1]``: the most
moment the flow gives). The surge force asks the propeller for ``X_P = X_c - X_R``, so
``n = shaft_speed(X_c - X_R)`` (:func:`~usvjax.vessels.mmg_actuators.shaft_speed_for`)
within ``[n_min, n_max]``; ``U_R`` depends on n through the slipstream and ``X_R`` on
delta, so n solves ``n = shaft_speed(X_c - X_R(delta(n)))`` by Newton's method (the
slope by forward differentiation, damped where it would not contract), four rounds from
``n = shaft_speed(X_c)``: a fixed number, so the program's structure does not depend on
the numbers; within reach the force given matches the command to about 1e-8 relative.
The sway force is the rudder's ``Y_R``, not commanded: the layout is underactuated
(trajectory tracking refuses it, :func:`~usvjax.elements.allocation.check_tracking`);
path following is its mode. The allocation is written for headway (``u > 0``): astern
the screw's side force (``Y_P``, ``N_P``, :mod:`usvjax.vessels.mmg`) is given, not
allocated for.

The hull's velocity is taken at the vessel's body origin, which the MMG coefficients
place at midship (``x_R``, ``x_H`` and ``x'_P``, ``l'_R`` are measured from there).

Scenario table ``[actuators.propeller_rudder]``: ``n_max`` [rps], ``n_min`` [rps]
(``-n_max``), ``delta_max_deg`` (35); on an MMG ship (``[vessel] family = "mmg"``) the
propeller's and rudder's coefficients are the ship's own; on another vessel any key of
:func:`~usvjax.vessels.mmg.kvlcc2`'s table that the propeller and rudder read (``L``,
``D_p``, ``A_R``, ``H_R``, ``x_R``, ``x_H`` per L, ``k_0`` ...; KVLCC2's by default) and
``rho``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import jax
import jax.numpy as jnp

from usvjax.elements.base import ElementContext, ElementKind
from usvjax.validation import real
from usvjax.vec3 import Vec3, as_vec3
from usvjax.vessels.mmg import MMGShip, kvlcc2
from usvjax.vessels.mmg_actuators import (
    nonzero,
    propeller_rudder,
    propeller_thrust,
    rudder_cross_flow,
    rudder_forces,
    rudder_inflow,
    rudder_normal_force,
    shaft_speed_for,
    speed_and_drift,
    wake_fraction,
)

__all__ = ["PropellerRudder", "propeller_rudder_of", "PROPELLER_RUDDER", "TABLE_KEYS"]

#: The keys of :func:`kvlcc2`'s table a ``[actuators.propeller_rudder]`` table may give on
#: a vessel that is not an MMG ship: the coefficients the propeller and the rudder read
#: (``H_R`` for ``eta``, the lengths per L).
TABLE_KEYS = frozenset({
    "L", "D_p", "A_R", "H_R", "f_alpha", "epsilon", "t_R", "x_R", "a_H", "x_H",
    "gamma_R_minus", "gamma_R_plus", "l_R", "kappa", "t_P", "w_P0", "x_P", "C_1",
    "C_2_plus", "C_2_minus", "k_0", "k_1", "k_2", "k_astern", "Y_P_astern", "N_P_astern",
})  # fmt: skip

_ROUNDS = 4


class PropellerRudder(NamedTuple):
    """The propeller and rudder of the module docstring; every number a leaf.

    Attributes:
        ship: the MMG ship whose propeller and rudder coefficients they are (its hull's
            are not read).
        n_max, n_min: the shaft speed's limits [rps].
        delta_max: the rudder angle's limit [rad].
    """

    ship: MMGShip
    n_max: jnp.ndarray
    n_min: jnp.ndarray
    delta_max: jnp.ndarray
    reads_hull = True
    sway = False  # the rudder's Y_R follows N_R: no sway force of its own

    def inputs(self, tau, V):
        """``(n, delta)``: the shaft speed and rudder angle for the command ``tau`` at the
        hull's velocity ``V`` through the water (module docstring)."""
        tau, V = as_vec3(tau), as_vec3(V)
        U, beta = speed_and_drift(V.u, V.v)
        p = self.ship
        rd = V.r * p.L / nonzero(U)
        u_P = V.u * (1 - wake_fraction(p, beta, rd))
        v_R = rudder_cross_flow(p, U, beta, rd)
        c = -tau.z / (p.x_R + p.a_H * p.x_H)  # F_N cos(delta) of the moment

        def shaft(X_P):
            n = shaft_speed_for(X_P, u_P, p.D_p, (p.k_0, p.k_1, p.k_2),
                                p.k_astern, p.t_P, p.rho)  # fmt: skip
            return jnp.clip(n, self.n_min, self.n_max)

        def rudder(n):  # delta for the moment at the slipstream of n, and n's update
            u_R = rudder_inflow(p, n, u_P, propeller_thrust(p, n, u_P)[1])
            g = jnp.arctan2(v_R, u_R)
            K = 0.5 * p.rho * p.A_R * p.f_alpha * (u_R**2 + v_R**2)
            # the asin's slope is infinite at +-1: its argument kept just inside
            s = jnp.clip(2 * c / nonzero(K) + jnp.sin(g), -1 + 1e-9, 1 - 1e-9)
            delta = jnp.clip((jnp.arcsin(s) + g) / 2, -self.delta_max, self.delta_max)
            X_R = rudder_forces(p, rudder_normal_force(p, u_R, v_R, delta), delta)[0]
            return shaft(tau.x - X_R), delta

        n = shaft(tau.x)
        for _ in range(_ROUNDS):  # Newton on rudder(n)[0] = n, damped where it would not contract
            (m, _), (slope, _) = jax.jvp(rudder, (n,), (jnp.ones_like(n),))
            n = jnp.clip(n - (m - n) / (jnp.minimum(slope, 0.9) - 1), self.n_min, self.n_max)
        return n, rudder(n)[1]

    def deliver(self, tau, V) -> Vec3:
        """What the propeller and rudder give at :meth:`inputs` (module docstring)."""
        n, delta = self.inputs(tau, V)
        f = propeller_rudder(self.ship, V, n, delta)
        return Vec3(f.X_P + f.X_R, f.Y_R + f.Y_P, f.N_R + f.N_P)

    def shortfall(self, tau, V) -> Vec3:
        """1 in surge or yaw where the given force falls short of ``tau`` (beyond 1e-6
        relative: above the four rounds' residual), else 0; 0 in sway, which is not commanded."""
        tau, given = as_vec3(tau), self.deliver(tau, V)

        def short(a, b):
            return (jnp.abs(b - a) > 1e-6 * (1.0 + jnp.abs(a))).astype(a.dtype)

        return Vec3(short(tau.x, given.x), jnp.zeros_like(tau.y), short(tau.z, given.z))


def propeller_rudder_of(ship: MMGShip, n_max, *, n_min=None, delta_max_deg=35.0,
                        where="propeller_rudder") -> PropellerRudder:  # fmt: skip
    """The element of ``ship``'s propeller and rudder, validated.

    Args:
        ship: an MMG ship (:func:`~usvjax.vessels.mmg.kvlcc2`), whose coefficients it takes.
        n_max: the largest shaft speed ahead [rps], > 0.
        n_min: the largest astern [rps], < 0 (``-n_max``).
        delta_max_deg: the rudder's limit [deg], in (0, 60] (35).
        where: how the errors name the source.
    """
    n_max = real(n_max, f"{where} n_max", positive=True, maximum=1e4)
    n_min = -n_max if n_min is None else real(n_min, f"{where} n_min")
    if n_min >= 0:
        raise ValueError(f"{where} n_min must be < 0 (astern), got {n_min}")
    limit = real(delta_max_deg, f"{where} delta_max_deg", positive=True, maximum=60.0)
    lever = float(ship.x_R + ship.a_H * ship.x_H)
    if lever >= 0:
        raise ValueError(f"{where}: x_R + a_H x_H must be < 0 (the rudder aft of midship), "
                         f"got {lever:.4g} m")  # fmt: skip
    f = jnp.asarray
    return PropellerRudder(ship, f(n_max), f(n_min), f(math.radians(limit)))


def _build(table: dict, context: ElementContext) -> PropellerRudder:
    where = "[actuators.propeller_rudder]"
    if "n_max" not in table:
        raise ValueError(f"{where} needs n_max")
    own = {k: v for k, v in table.items() if k in TABLE_KEYS | {"rho"}}
    if isinstance(context.plant, MMGShip):
        if own:
            raise ValueError(f"{where} {sorted(own)}: on an MMG ship the propeller and "
                             "rudder are the ship's own (set them in [vessel])")  # fmt: skip
        ship = context.plant
    else:
        ship = kvlcc2(**{k: real(v, f"{where} {k}") for k, v in own.items()})
    return propeller_rudder_of(ship, table["n_max"], n_min=table.get("n_min"),
                               delta_max_deg=table.get("delta_max_deg", 35.0),
                               where=where)  # fmt: skip


PROPELLER_RUDDER = ElementKind(
    name="propeller_rudder",
    keys=frozenset({"n_max", "n_min", "delta_max_deg"}) | TABLE_KEYS | {"rho"},
    build=_build,
    summary="one propeller and a rudder as MMG (K_T(J), slipstream, flow straightening, "
    "hull-rudder interaction): the surge and yaw command met by shaft speed and rudder angle",
    keys_doc={
        "n_max": "largest shaft speed ahead [rps], > 0",
        "n_min": "largest shaft speed astern [rps], < 0 (-n_max)",
        "delta_max_deg": "rudder angle limit [deg], in (0, 60] (35)",
        **dict.fromkeys(
            sorted(TABLE_KEYS | {"rho"}),
            "on a vessel that is not an MMG ship: "
            "the MMG table's coefficient ([vessel] family = 'mmg'; KVLCC2's by "
            "default, rho 1025); on an MMG ship the ship's own",
        ),
    },  # fmt: skip
    section="actuators",
)
