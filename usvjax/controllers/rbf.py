"""The RBF network (24)-(30) that approximates d_m in C4, with its input map.

``d_m_hat = W_hat h(p)``, ``h_j(p) = exp(-||s * p - c_j||^2 / b^2)``,
``p = [eta_d_dot, e_dot, eta_d, e]`` (25), adaptive law ``W_hat_dot = s h(p)^T / delta`` (30).
The paper gives no node count, centres or width: they are configuration
(docs/design.md section 6); the defaults are n = 5, c_j = (-1 + 0.5 (j - 1)) * ones(12), b = 10.

The per-component scale ``s`` (the *input map*) is ours; the paper's (26) is ``s = 1``.
The centres live in the mapped space ``s * p``, so the tuner moves them in the map's
units (a step of 0.05 is 5 % of an operating range on the "scaled" map).
Why a map at all: p holds eta_d (tens of metres) beside errors of ~1e-3 m, so with the
paper's map every Gaussian vanishes once the ship has left the origin. The maps
(:data:`INPUT_MAPS`):

- ``"paper"``: ``s = 1`` (26) as printed;
- ``"errors"``: ``s = 1`` on e_dot and e, 0 on eta_d_dot and eta_d: the network sees
  ``[e, e_dot]`` only (its default centres are 0 in the dropped components, which then
  add nothing to the distance);
- ``"scaled"``: ``s_k = 1 / r_k`` with the operating ranges :data:`OPERATING_RANGES`
  (every component of order one over SET1/SET2 with the section V gains), so the
  default centres in [-1, 1] span each component's range.
"""

from __future__ import annotations

import math

import jax.numpy as jnp
import numpy as np

from usvjax.backend.once import one_call

__all__ = [
    "INPUT_MAPS",
    "OPERATING_RANGES",
    "default_centres",
    "input_scale_of",
    "rbf_input",
    "rbf_features",
]

INPUT_SIZE = 12
INPUT_MAPS = ("paper", "errors", "scaled")

#: Operating range r_k of each component of p (25) for the "scaled" map, in p's order
#: [eta_d_dot, e_dot, eta_d, e]: SET1/SET2 reach 5 m/s and 0.2 rad/s, 85 m and 7.9 rad;
#: C3/C4 with the section V gains keep |e| <= 2e-3 m and |e_dot| <= 1.2e-2 m/s
#: (0.16 rad/s in yaw at SET2's joints), so errors are scaled by 1e-3 and 1e-2.
OPERATING_RANGES = (
    (5.0, 5.0, 0.5),  # eta_d_dot [m/s, m/s, rad/s]
    (0.01, 0.01, 0.01),  # e_dot
    (50.0, 50.0, 2 * math.pi),  # eta_d [m, m, rad]
    (0.001, 0.001, 0.001),  # e
)


def input_scale_of(input_map: str) -> np.ndarray:
    """The (12,) scale s of an input map (module docstring), on the host (a gain's
    default, made before any program).

    Args:
        input_map: one of :data:`INPUT_MAPS`.
    """
    if input_map == "paper":
        return np.ones(INPUT_SIZE)
    if input_map == "errors":
        return np.array([0.0] * 3 + [1.0] * 3 + [0.0] * 3 + [1.0] * 3)
    if input_map == "scaled":
        return 1.0 / np.array([r for block in OPERATING_RANGES for r in block])
    raise ValueError(f"unknown RBF input map {input_map!r}; choose one of {list(INPUT_MAPS)}")


def default_centres(n: int = 5, input_map: str = "paper") -> np.ndarray:
    """Centres as an (n, 12) array: c_j = (-1 + 0.5 (j - 1)) * ones(12), j = 1..n, on
    the host.

    In the mapped space ``s * p`` (module docstring); 0 in the components a map drops.

    Args:
        n: the number of nodes, >= 1.
        input_map: one of :data:`INPUT_MAPS`.
    """
    if n < 1:
        raise ValueError(f"the RBF network needs at least one node, got n = {n}")
    offsets = (-1.0 + 0.5 * np.arange(n, dtype=float))[:, None]
    return offsets * (input_scale_of(input_map)[None, :] > 0)


def rbf_input(ref, e, e_dot) -> tuple:
    """p (25) = [eta_d_dot, e_dot, eta_d, e] in R^12, as a tuple of 12 components."""
    return (*ref.eta_d_dot, *e_dot, *ref.eta_d, *e)


def rbf_features(p, centres: jnp.ndarray, width, scale=None) -> tuple:
    """h(p) (26)-(27) as a tuple of n components (``jnp.asarray`` gives the (n,) array).

    Args:
        p: a length-12 tuple of components (or a (12,) array).
        centres: the (n, 12) centres c_j, in the mapped space ``s * p``.
        width: the width b.
        scale: the (12,) input map s; None for the paper's (26), s = 1.

    Written per node and per input so a batch stays structure-of-arrays (see
    :mod:`usvjax.vec3`).
    """
    return _features(tuple(p[k] for k in range(INPUT_SIZE)), jnp.asarray(centres), width,
                     scale)  # fmt: skip


@one_call  # traced once per shapes for every law and program of a process
def _features(p, centres, width, scale):
    if scale is not None:
        p = tuple(p_k * scale[k] for k, p_k in enumerate(p))
    inv_b2 = 1.0 / width**2
    h = []
    for j in range(centres.shape[-2]):
        sq_dist = sum((p[k] - centres[j, k]) ** 2 for k in range(INPUT_SIZE))
        h.append(jnp.exp(-sq_dist * inv_b2))
    return tuple(h)
