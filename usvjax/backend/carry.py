"""A loop's initial carry batched like its state, so that ``vmap`` batches the body once.

Under ``vmap``, ``lax.scan`` finds which carried values are batched by a fixpoint: it
batches the body with the initial carry's batching, and batches it again each time a
value comes out batched that went in unbatched. A rollout starts its accumulators and
its divergence flag and time as constants, unbatched, which the first step makes
batched: three or four passes over the whole step, the loops inside it batched again in
each. With the initial carry batched wherever the state is, one pass does (fewer
primitives batched and traced: ``docs/performance.md``). The values are unchanged, bit
for bit: :func:`batched_like` adds a ``select`` whose two branches are one value (where
the batch shares its initial state, the optimized program is instruction for instruction
the one without it). A carried value that the fixpoint would have left unbatched (a count
that no rollout of the batch changes) is batched too.

Only :mod:`usvjax.simulation.scan` uses this module.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

__all__ = ["batched_like"]


def batched_like(tree, ref):
    """``tree`` unchanged; under ``vmap``, each leaf batched wherever a leaf of ``ref`` is.

    Args:
        tree: a loop's initial carry.
        ref: values batched wherever the loop's inputs are (the state it starts from).
    """
    leaves = jax.tree_util.tree_leaves(ref)
    if not leaves:
        return tree
    # its value does not matter (a select of one value both ways): only its batching
    p = functools.reduce(jnp.logical_and, [jnp.all(x == x) for x in leaves])
    return jax.tree_util.tree_map(lambda x: jnp.where(p, x, x), tree)
