"""A fusion boundary for XLA:CPU: compute a value once instead of once per consumer.

XLA fuses elementwise work into loops and, when a fused value feeds several consumer
loops, recomputes it inside each of them, transcendental subtrees included. Measured on
the C4 right-hand side under ``vmap``: 43 sin/cos/exp per evaluation where the equations
need 13, and the rollout 2-3x slower than with the boundaries below
(``benchmarks/README.md``). ``jax.lax.optimization_barrier`` would express this, but
XLA:CPU expands it away before fusion; a ``lax.cond`` on a runtime predicate is never
fused, so its outputs are written to memory once and read by every consumer.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["materialize"]


def _recompute(tree):
    # Never taken (see materialize); differs from the identity so XLA cannot merge the
    # two branches, and equals it for every finite value.
    return jax.tree_util.tree_map(lambda a: a + 0.0 * a, tree)


def materialize(tree, token):
    """Return ``tree`` unchanged, as a fusion boundary when ``token`` is traced.

    ``token`` is an unbatched traced scalar that is finite at run time (the simulation
    time). With ``token=None`` or a Python number this is the identity. Under ``vmap``
    with a batched token the cond becomes a select: still the identity, only without
    the boundary. Differentiable (forward and reverse) like any ``lax.cond``.
    """
    if token is None or not isinstance(token, jax.core.Tracer):
        return tree
    return jax.lax.cond(jnp.isfinite(token), lambda x: x, _recompute, tree)
