"""The RBF network (24)-(30) that approximates d_m in C4.

``d_m_hat = W_hat h(p)``, ``h_j(p) = exp(-||p - c_j||^2 / b^2)``,
``p = [eta_d_dot, e_dot, eta_d, e]`` (25), adaptive law ``W_hat_dot = s h(p)^T / delta`` (30).
The paper gives no node count, centres or width: they are configuration
(DESIGN.md section 6); the defaults are n = 5, c_j = (-1 + 0.5 (j - 1)) * ones(12), b = 10.
"""

from __future__ import annotations

import jax.numpy as jnp

__all__ = ["default_centres", "rbf_input", "rbf_features"]

INPUT_SIZE = 12


def default_centres(n: int = 5) -> jnp.ndarray:
    """Centres c_j = (-1 + 0.5 (j - 1)) * ones(12), j = 1..n, as an (n, 12) array."""
    if n < 1:
        raise ValueError(f"the RBF network needs at least one node, got n = {n}")
    offsets = -1.0 + 0.5 * jnp.arange(n, dtype=float)
    return offsets[:, None] * jnp.ones((1, INPUT_SIZE))


def rbf_input(ref, e, e_dot) -> tuple:
    """p (25) = [eta_d_dot, e_dot, eta_d, e] in R^12, as a tuple of 12 components."""
    return (*ref.eta_d_dot, *e_dot, *ref.eta_d, *e)


def rbf_features(p, centres: jnp.ndarray, width) -> tuple:
    """h(p) (26)-(27) as a tuple of n components (``jnp.asarray`` gives the (n,) array).

    ``p`` is a length-12 tuple of components (or a (12,) array). Written per node and
    per input so a batch stays structure-of-arrays (see :mod:`usvjax.vec3`).
    """
    p = tuple(p[k] for k in range(INPUT_SIZE))
    centres = jnp.asarray(centres)
    inv_b2 = 1.0 / width**2
    h = []
    for j in range(centres.shape[-2]):
        sq_dist = sum((p[k] - centres[j, k]) ** 2 for k in range(INPUT_SIZE))
        h.append(jnp.exp(-sq_dist * inv_b2))
    return tuple(h)
