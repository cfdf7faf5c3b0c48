"""Tangents for a loop's carry from its first trip: :func:`with_tangents`.

JAX differentiates a ``lax.scan`` by finding which parts of its carry have a nonzero
tangent: it linearises the loop's body with the tangents of the carry's start, and
again, with more of them, each time a trip gives a part of the carry one (a fixed
point), and each pass goes through every loop and call nested in the body. A
rollout's start (the pose, the observer's and the network's states, the accumulators)
depends on none of the gains, so a gradient with respect to them linearised the
body first with the gains' tangents alone and then with the state's: two passes, each
through the closed loop's right-hand side in every RK4 stage, and as many again in a
step split at a joint of the reference, whose aux starts as zeros.

Given a tangent at its start wherever the inputs it names have one, the loop converges
in its first pass: a C4 gradient on SET2 traces in about a third less time
(docs/performance.md, ``benchmarks/compile_time.py``). A rollout with a
``jax.checkpoint`` of each step (the tuning loss) linearises its step once already and
gains nothing. The gradient is the same to the
bit: the added tangents are zeros, which the fixed point would have found for the parts
that gain a tangent; the few that never do (three scalars of a C4 rollout's carry) carry
a zero tangent they would otherwise not have. In a program without differentiation it
is the identity and adds no operation.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["with_tangents"]


def _inexact(x) -> bool:
    return jnp.issubdtype(jnp.result_type(x), jnp.inexact)


@jax.custom_jvp
def _identity(tree, anchors):
    del anchors
    return tree


@_identity.defjvp
def _identity_jvp(primals, tangents):
    tree, _ = primals
    d_tree, d_anchors = tangents
    # custom_jvp hands the rule zeros where an input has no tangent, but a tangent that
    # depends on no input's is still JAX's symbolic zero: each depends on the anchors',
    # through a select never taken, so that the transpose adds exact zeros to their
    # cotangents (never 0 * inf)
    link = sum(jnp.sum(d) for d in d_anchors)

    def linked(p, d):
        return d + jnp.where(False, link, 0).astype(d.dtype) if _inexact(p) else d

    return tree, jax.tree_util.tree_map(linked, tree, d_tree)


def with_tangents(tree, anchors):
    """``tree``; under differentiation with respect to any of ``anchors``, with a
    tangent for each of its inexact leaves (zeros where it has none).

    Args:
        tree: a loop's carry at its start.
        anchors: the inputs the loop's body reads whose tangents should reach the whole
            carry from the first trip (a rollout's gains); only their inexact arrays are
            looked at.
    """
    leaves = [a for a in jax.tree_util.tree_leaves(anchors) if _inexact(a)]
    if not leaves:
        return tree
    return _identity(tree, leaves)
