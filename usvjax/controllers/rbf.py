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


def rbf_input(ref, e, e_dot) -> jnp.ndarray:
    """p (25) = [eta_d_dot, e_dot, eta_d, e] in R^12."""
    return jnp.concatenate([ref.eta_d_dot, e_dot, ref.eta_d, e])


def rbf_features(p: jnp.ndarray, centres: jnp.ndarray, width: jnp.ndarray) -> jnp.ndarray:
    """h(p) (26)-(27), shape (n,)."""
    sq_dist = jnp.sum((p[None, :] - centres) ** 2, axis=1)
    return jnp.exp(-sq_dist / width**2)
