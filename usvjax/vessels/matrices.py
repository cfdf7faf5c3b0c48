"""The matrices (6), (8)-(10) and the earth-frame (12) of a
:class:`~usvjax.vessels.hull.VesselParams`, built explicitly: for checks, the
linearisation and the tests. The rollout never builds them: it applies the products of
:mod:`usvjax.vessels.hull` (``mass_times`` ...), which the tests check against these.
"""

from __future__ import annotations

import jax.numpy as jnp
from jax.typing import ArrayLike

from usvjax.vec3 import Vec3
from usvjax.vessels.hull import (
    VesselParams,
    _coriolis_entries,
    _damping_entries,
    _mass_entries,
    skew_times,
)

__all__ = [
    "rotation", "rotation_rate_skew", "mass_matrix", "mass_matrix_inverse", "coriolis_matrix",
    "damping_matrix", "earth_frame_matrices",
]  # fmt: skip


def rotation(psi: jnp.ndarray) -> jnp.ndarray:
    """R(psi), body to earth frame (6)."""
    c, s = jnp.cos(psi), jnp.sin(psi)
    zero, one = jnp.zeros_like(psi), jnp.ones_like(psi)
    return jnp.array([[c, -s, zero], [s, c, zero], [zero, zero, one]])


def rotation_rate_skew(r: jnp.ndarray) -> jnp.ndarray:
    """S(r) as a matrix: the columns of :func:`skew_times` applied to the unit vectors."""
    r = jnp.asarray(r)
    one, zero = jnp.ones_like(r), jnp.zeros_like(r)
    columns = [skew_times(r, Vec3(*(one if i == j else zero for i in range(3)))) for j in range(3)]
    return jnp.stack([jnp.stack(tuple(c)) for c in columns], axis=1)


def mass_matrix(p: VesselParams, xp=jnp) -> jnp.ndarray:
    """M' (8): rigid-body plus added mass, body frame; for a batch, (3, 3, batch).

    Args:
        p: the vessel.
        xp: the array module: ``jax.numpy``, or NumPy for the check on the host
            (:func:`~usvjax.vessels.hull.validate_vessel`).
    """
    m11, m22, m23, m32, m33 = xp.broadcast_arrays(*_mass_entries(p))
    zero = xp.zeros_like(m11)
    return xp.array([[m11, zero, zero], [zero, m22, m23], [zero, m32, m33]])


def mass_matrix_inverse(p: VesselParams) -> jnp.ndarray:
    """M'^-1 in closed form (surge decoupled, a 2x2 block in sway-yaw).

    Cheaper and exact compared to a general 3x3 solve inside the integrator.
    """
    m11, m22, m23, m32, m33 = _mass_entries(p)
    det = m22 * m33 - m23 * m32
    zero = jnp.zeros_like(m11)
    return jnp.array(
        [[1.0 / m11, zero, zero], [zero, m33 / det, -m23 / det], [zero, -m32 / det, m22 / det]]
    )


def coriolis_matrix(p: VesselParams, V: jnp.ndarray) -> jnp.ndarray:
    """C'(V) (9), skew-symmetric, built from the entries m11, m22, m23 of M'."""
    c13, c23 = _coriolis_entries(p, V[0], V[1], V[2])
    zero = jnp.zeros_like(c13)
    return jnp.array([[zero, zero, c13], [zero, zero, c23], [-c13, -c23, zero]])


def damping_matrix(p: VesselParams, V: jnp.ndarray) -> jnp.ndarray:
    """D'(V) (10), plus the optional nonlinear terms of docs/design.md section 2.

    With the nonlinear coefficients zero (both presets) this is the paper's constant
    ``D' = -[[X_u,0,0],[0,Y_v,Y_r],[0,N_v,N_r]]``.
    """
    d11, d22, d23, d32, d33 = _damping_entries(p, V[0], V[1], V[2])
    zero = jnp.zeros_like(d11)
    return jnp.array([[d11, zero, zero], [zero, d22, d23], [zero, d32, d33]])


def earth_frame_matrices(
    p: VesselParams, psi: ArrayLike, V: ArrayLike
) -> tuple[jnp.ndarray, jnp.ndarray, jnp.ndarray]:
    """(M0, C0, D0) of the Lagrange form (12).

    ``M0 = R M' R^T``, ``C0 = R (C'(V) - M' S(r)) R^T``, ``D0 = R D' R^T``.

    Args:
        p: the vessel.
        psi: the heading [rad].
        V: the body velocity [u, v, r], a (3,) array.
    """
    R = rotation(psi)
    Mb = mass_matrix(p)
    M0 = R @ Mb @ R.T
    C0 = R @ (coriolis_matrix(p, V) - Mb @ rotation_rate_skew(V[2])) @ R.T
    D0 = R @ damping_matrix(p, V) @ R.T
    return M0, C0, D0
