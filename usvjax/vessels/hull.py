"""CyberShip II vessel model: parameters, the matrices (8)-(10) and the earth frame (12).

Everything here is a pure function of a :class:`VesselParams` pytree whose leaves are
arrays, so a batch of perturbed vessels is just a batched ``VesselParams`` under
``jax.vmap``.

Conventions (docs/design.md sections 1-3): earth-frame pose ``eta = [x, y, psi]``, body
velocity ``V = [u, v, r]``, ``eta_dot = R(psi) V`` (5)-(6); ``psi`` is never wrapped.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from usvjax.registry import Registry
from usvjax.validation import _concrete, as_float_array, check_fields_finite, check_positive
from usvjax.vec3 import Vec3, Vec3Like, as_vec3
from usvjax.vessels.base import Vessel

__all__ = [
    "VesselParams",
    "PRESETS",
    "register_vessel",
    "make_vessel",
    "cybership2",
    "paper_table1",
    "with_nonlinear_damping",
    "skew_times",
    "Heading",
    "mass_times",
    "mass_solve",
    "coriolis_times",
    "damping_times",
    "body_acceleration",
    "validate_vessel",
]


class VesselParams(NamedTuple):
    """Rigid-body, added-mass and damping coefficients of a 3-DOF surface vessel.

    Names follow the paper's Table 1 (SNAME notation): ``X_udot`` is X_u-dot, etc.
    The nonlinear-damping coefficients (docs/design.md section 2, Skjetne et al. 2004) are
    named with the absolute value dropped: ``X_uu`` is X_|u|u, ``Y_rv`` is Y_|r|v, and so
    on. They are zero in both presets (the paper uses linear damping only); use
    :func:`with_nonlinear_damping` for the richer "true plant".
    """

    m: jnp.ndarray
    Iz: jnp.ndarray
    xg: jnp.ndarray
    X_udot: jnp.ndarray
    Y_vdot: jnp.ndarray
    Y_rdot: jnp.ndarray
    N_vdot: jnp.ndarray
    N_rdot: jnp.ndarray
    X_u: jnp.ndarray
    Y_v: jnp.ndarray
    Y_r: jnp.ndarray
    N_v: jnp.ndarray
    N_r: jnp.ndarray
    X_uu: jnp.ndarray
    X_uuu: jnp.ndarray
    Y_vv: jnp.ndarray
    Y_rv: jnp.ndarray
    Y_vr: jnp.ndarray
    Y_rr: jnp.ndarray
    N_vv: jnp.ndarray
    N_rv: jnp.ndarray
    N_vr: jnp.ndarray
    N_rr: jnp.ndarray

    # the Vessel protocol (usvjax.vessels.base), by the module's functions below
    def mass_times(self, w) -> Vec3:
        """M' w (8)."""
        return mass_times(self, w)

    def mass_solve(self, w) -> Vec3:
        """M'^-1 w."""
        return mass_solve(self, w)

    def coriolis_times(self, V, w) -> Vec3:
        """C'(V) w (9)."""
        return coriolis_times(self, V, w)

    def damping_times(self, V, w) -> Vec3:
        """D'(V) w (10)."""
        return damping_times(self, V, w)

    def validate(self, name: str = "vessel") -> VesselParams:
        """:func:`validate_vessel`."""
        return validate_vessel(self, name)


_ZERO_NONLINEAR = dict(
    X_uu=0.0, X_uuu=0.0, Y_vv=0.0, Y_rv=0.0, Y_vr=0.0, Y_rr=0.0,
    N_vv=0.0, N_rv=0.0, N_vr=0.0, N_rr=0.0,
)  # fmt: skip

#: Skjetne, Smogeli & Fossen (2004), the paper's refs [39], [40] (docs/design.md section 2).
_CYBERSHIP2 = dict(
    m=23.8, Iz=1.76, xg=0.046,
    X_udot=-2.0, Y_vdot=-10.0, Y_rdot=0.0, N_vdot=0.0, N_rdot=-1.0,
    X_u=-0.72253, Y_v=-0.88965, Y_r=-7.25, N_v=0.0313, N_r=-1.9,
    **_ZERO_NONLINEAR,
)  # fmt: skip

#: Table 1 exactly as printed; its blank N_vdot is set equal to Y_rdot so M' is symmetric.
_PAPER_TABLE1 = dict(_CYBERSHIP2, Y_rdot=-0.1, N_vdot=-0.1, N_rdot=-0.1)

#: Nonlinear damping of the same 2004 source (docs/design.md section 2).
NONLINEAR_DAMPING = dict(
    X_uu=-1.32742, X_uuu=-5.86643, Y_vv=-36.47287, Y_rv=-0.805, Y_vr=-0.845, Y_rr=-3.45,
    N_vv=3.95645, N_rv=0.130, N_vr=0.080, N_rr=-0.75,
)  # fmt: skip

#: Vessel coefficient sets by name (entry-point group ``usvjax.vessels``: a dict of
#: :class:`VesselParams` fields).
PRESETS: Registry[dict] = Registry("vessel preset", "usvjax.vessels", dict)


def register_vessel(name: str, coefficients: dict, *, replace: bool = False) -> dict:
    """Make a vessel preset available by name (``make_vessel(name)``, ``--preset``).

    Args:
        name: the preset's name.
        coefficients: every :class:`VesselParams` field (nonlinear damping may be left
            out: zero).
        replace: allow replacing a preset of the same name.
    """
    values = dict(_ZERO_NONLINEAR, **coefficients)
    missing = sorted(set(VesselParams._fields) - set(values))
    unknown = sorted(set(values) - set(VesselParams._fields))
    if missing or unknown:
        raise ValueError(f"vessel preset {name!r}: missing {missing}, unknown {unknown}")
    return PRESETS.register(name, values, replace=replace)


register_vessel("cybership2", _CYBERSHIP2)
register_vessel("paper_table1", _PAPER_TABLE1)


def validate_vessel(params: VesselParams, name: str = "vessel") -> VesselParams:
    """Reject non-finite values, non-positive m or Iz, and a singular M'.

    Works on a single vessel or a batch (every leaf with a leading batch axis).
    Traced values are skipped: validation happens at the edge, on concrete numbers.
    """
    if not isinstance(params, VesselParams):
        if isinstance(params, Vessel) and isinstance(params, tuple):
            return params.validate(name)
        raise ValueError(
            f"{name} must be VesselParams or a Vessel (usvjax.vessels), got {type(params).__name__}"
        )
    check_fields_finite(params, f"{name}.")
    check_positive(params.m, f"{name}.m (mass)")
    check_positive(params.Iz, f"{name}.Iz (yaw inertia)")
    leaves = [_concrete(x) for x in params]
    if any(x is None for x in leaves):  # traced: nothing to check here
        return params
    from usvjax.vessels.matrices import mass_matrix  # matrices imports this module

    # M' (8) on the host (jnp here would compile a program per operation), batch first
    m_body = mass_matrix(VesselParams(*leaves), xp=np)
    m_body = np.moveaxis(m_body, (0, 1), (-2, -1)).reshape(-1, 3, 3)
    det = np.linalg.det(m_body)
    scale = np.max(np.abs(m_body), axis=(1, 2)) ** 3
    if np.any(np.abs(det) <= 1e-12 * scale):
        raise ValueError(
            f"{name}: the inertia matrix M' (8) is singular "
            f"(det = {det[np.argmin(np.abs(det))]:.3g}); check the added-mass coefficients "
            "X_udot, Y_vdot, Y_rdot, N_vdot, N_rdot"
        )
    sym_eigs = np.linalg.eigvalsh(0.5 * (m_body + np.swapaxes(m_body, 1, 2)))
    if np.any(sym_eigs <= 0):
        raise ValueError(
            f"{name}: the inertia matrix M' (8) is not positive definite (smallest eigenvalue "
            f"of its symmetric part {sym_eigs.min():.3g}); check m, Iz and the added masses"
        )
    return params


def make_vessel(preset: str = "cybership2", **overrides: float) -> VesselParams:
    """Build validated vessel parameters from a preset, with optional overrides.

    Args:
        preset: ``"cybership2"`` (default, Skjetne et al. 2004) or ``"paper_table1"``
            (Table 1 as printed).
        **overrides: any :class:`VesselParams` field, e.g. ``m=25.0``.

    >>> from usvjax import make_vessel
    >>> float(make_vessel("cybership2", m=25.0).m)
    25.0
    """
    PRESETS.lookup(preset)  # an unknown name: ValueError naming the registered ones
    unknown = set(overrides) - set(VesselParams._fields)
    if unknown:
        raise ValueError(f"unknown vessel parameter(s) {sorted(unknown)}")
    values = dict(PRESETS[preset], **overrides)
    params = VesselParams(**{k: jnp.asarray(as_float_array(v, k)) for k, v in values.items()})
    return validate_vessel(params, name=f"vessel({preset!r})")


def cybership2(**overrides: float) -> VesselParams:
    """The default CyberShip II preset (docs/design.md section 2).

    Args:
        **overrides: any :class:`VesselParams` field, e.g. ``m=25.0``.
    """
    return make_vessel("cybership2", **overrides)


def paper_table1(**overrides: float) -> VesselParams:
    """Table 1 of the paper as printed (N_vdot := Y_rdot), docs/design.md section 2.

    Args:
        **overrides: any :class:`VesselParams` field.
    """
    return make_vessel("paper_table1", **overrides)


def with_nonlinear_damping(params: VesselParams) -> VesselParams:
    """Return ``params`` with the 2004 source's nonlinear damping switched on.

    Args:
        params: the vessel (its other coefficients are kept).
    """
    return params._replace(
        **{k: jnp.full_like(getattr(params, k), v) for k, v in NONLINEAR_DAMPING.items()}
    )


def skew_times(r: ArrayLike, w: Vec3Like) -> Vec3:
    """S(r) w with S(r) = R^T R_dot = [[0,-r,0],[r,0,0],[0,0,0]] (docs/design.md section 3)."""
    w = as_vec3(w)
    return Vec3(-r * w.y, r * w.x, 0.0 * r)


class Heading(NamedTuple):
    """cos and sin of psi, computed once: R(psi) (6) applied without building the matrix."""

    c: jnp.ndarray
    s: jnp.ndarray

    @classmethod
    def of(cls, psi) -> Heading:
        """Heading of ``psi`` (inside a rollout, a law asks its context:
        :meth:`usvjax.backend.StepContext.heading`)."""
        return cls(jnp.cos(psi), jnp.sin(psi))

    def to_earth(self, w) -> Vec3:
        """R(psi) w: body frame to earth frame (5)."""
        w = as_vec3(w)
        return Vec3(self.c * w.x - self.s * w.y, self.s * w.x + self.c * w.y, w.z)

    def to_body(self, w) -> Vec3:
        """R(psi)^T w: earth frame to body frame."""
        w = as_vec3(w)
        return Vec3(self.c * w.x + self.s * w.y, -self.s * w.x + self.c * w.y, w.z)


def _mass_entries(p: VesselParams):
    m11 = p.m - p.X_udot
    m22 = p.m - p.Y_vdot
    m23 = p.m * p.xg - p.Y_rdot
    m32 = p.m * p.xg - p.N_vdot
    m33 = p.Iz - p.N_rdot
    return m11, m22, m23, m32, m33


def _coriolis_entries(p: VesselParams, u, v, r):
    """c13 and c23 of C'(V) (9), from the entries m11, m22, m23 of M'."""
    m11, m22, m23, _, _ = _mass_entries(p)
    return -m22 * v - m23 * r, m11 * u


def _damping_entries(p: VesselParams, u, v, r):
    """The nonzero entries of D'(V) (10), with docs/design.md section 2's nonlinear terms."""
    au, av, ar = jnp.abs(u), jnp.abs(v), jnp.abs(r)
    d11 = -p.X_u - p.X_uu * au - p.X_uuu * u**2
    d22 = -p.Y_v - p.Y_vv * av - p.Y_rv * ar
    d23 = -p.Y_r - p.Y_vr * av - p.Y_rr * ar
    d32 = -p.N_v - p.N_vv * av - p.N_rv * ar
    d33 = -p.N_r - p.N_vr * av - p.N_rr * ar
    return d11, d22, d23, d32, d33


# The products below are the matrices (8)-(10) applied to a vector, written out so the
# hot path never builds a 3x3 matrix (see usvjax.vec3 for why). Tests check each one
# against the matrix form.


def mass_times(p: VesselParams, w: Vec3Like) -> Vec3:
    """M' w (8)."""
    if not isinstance(p, VesselParams):  # another vessel type (usvjax.vessels)
        return p.mass_times(w)
    m11, m22, m23, m32, m33 = _mass_entries(p)
    w = as_vec3(w)
    return Vec3(m11 * w.x, m22 * w.y + m23 * w.z, m32 * w.y + m33 * w.z)


def mass_solve(p: VesselParams, w: Vec3Like) -> Vec3:
    """M'^-1 w in closed form (surge decoupled, a 2x2 block in sway-yaw)."""
    if not isinstance(p, VesselParams):  # another vessel type (usvjax.vessels)
        return p.mass_solve(w)
    m11, m22, m23, m32, m33 = _mass_entries(p)
    w = as_vec3(w)
    det = m22 * m33 - m23 * m32
    return Vec3(w.x / m11, (m33 * w.y - m23 * w.z) / det, (m22 * w.z - m32 * w.y) / det)


def coriolis_times(p: VesselParams, V: Vec3Like, w: Vec3Like) -> Vec3:
    """C'(V) w (9)."""
    if not isinstance(p, VesselParams):  # another vessel type (usvjax.vessels)
        return p.coriolis_times(V, w)
    V, w = as_vec3(V), as_vec3(w)
    c13, c23 = _coriolis_entries(p, V.u, V.v, V.r)
    return Vec3(c13 * w.z, c23 * w.z, -c13 * w.x - c23 * w.y)


def damping_times(p: VesselParams, V: Vec3Like, w: Vec3Like) -> Vec3:
    """D'(V) w (10), with the optional nonlinear terms of docs/design.md section 2."""
    if not isinstance(p, VesselParams):  # another vessel type (usvjax.vessels)
        return p.damping_times(V, w)
    V, w = as_vec3(V), as_vec3(w)
    d11, d22, d23, d32, d33 = _damping_entries(p, V.u, V.v, V.r)
    return Vec3(d11 * w.x, d22 * w.y + d23 * w.z, d32 * w.y + d33 * w.z)


def body_acceleration(
    p: VesselParams, psi: ArrayLike | Heading, V: Vec3Like, tau: Vec3Like, d_earth: Vec3Like
) -> Vec3 | jnp.ndarray:
    """V_dot from the body-frame ODE (7): M' V_dot + C'V + D'V = tau + R^T d.

    ``d_earth`` is the earth-frame disturbance d_m + d_s added on the right of (12).
    ``psi`` is an angle or a :class:`Heading`. Returns a :class:`~usvjax.vec3.Vec3` when
    ``V`` is one, else a ``(3,)`` array.
    """
    heading = psi if isinstance(psi, Heading) else Heading.of(psi)
    Vv = as_vec3(V)
    rhs = (
        as_vec3(tau)
        + heading.to_body(d_earth)
        - coriolis_times(p, Vv, Vv)
        - damping_times(p, Vv, Vv)
    )
    V_dot = mass_solve(p, rhs)
    return V_dot if isinstance(V, Vec3) else jnp.asarray(V_dot)
