"""A fusion boundary for XLA:CPU: compute a value once instead of once per consumer.

XLA fuses elementwise work into loops and, when a fused value feeds several consumer
loops, recomputes it inside each of them, transcendental subtrees included; on the
batched C4 right-hand side that tripled the sin/cos/exp evaluated per step.
``jax.lax.optimization_barrier`` would express a boundary, but XLA:CPU expands it away
before fusion; a ``lax.cond`` on a runtime predicate is never fused, so its outputs are
written to memory once and read by every consumer.

The reverse pass has the same problem on cotangents: the cotangent of a value used in
many places is a sum that XLA fuses into, and so recomputes in, each consumer.
:func:`materialize_cotangent` places a boundary on a cotangent only (the forward pass is
unchanged). A boundary costs no copy (see :func:`_pass_through`), only the cond's
dispatch. The measured effect of each boundary is in ``benchmarks/README.md``.

Only :mod:`usvjax.backend.context` uses this module; the equations never do.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

__all__ = ["materialize", "materialize_cotangent"]


def _pass_through(tree):
    # The never-taken branch (see materialize). JAX keeps a cond whose branches differ
    # and XLA:CPU then expands the barrier to nothing, so both branches return their
    # operand buffers and the cond copies nothing. (A branch that computed `a + 0 * a`
    # made XLA give the cond fresh output buffers and copy every leaf in the taken
    # branch.)
    return jax.lax.optimization_barrier(tree)


def _cond_identity(tree, token):
    return jax.lax.cond(jnp.isfinite(token), lambda x: x, _pass_through, tree)


def materialize(tree, token):
    """Return ``tree`` unchanged, as a fusion boundary when ``token`` is traced.

    ``token`` is an unbatched traced scalar that is finite at run time (the simulation
    time). With ``token=None`` or a Python number this is the identity. Under ``vmap``
    with a batched token the cond becomes a select: still the identity, only without
    the boundary. Differentiable (forward and reverse) like any ``lax.cond``; its
    transpose is again a cond, so the cotangent is a boundary too.
    """
    if token is None or not isinstance(token, jax.core.Tracer):
        return tree
    return _cond_identity(tree, token)


@jax.custom_jvp
def _cotangent_boundary(tree, token):
    return tree


@_cotangent_boundary.defjvp
def _cotangent_boundary_jvp(primals, tangents):
    # The tangent goes through a cond, which transposes to a cond: in reverse mode the
    # cotangent is materialized once. (A custom_jvp, not a custom_vjp, so forward-mode
    # autodiff works too; there the tangent gets the boundary.)
    tree, token = primals
    tree_dot, _ = tangents
    return tree, _cond_identity(tree_dot, token)


def materialize_cotangent(tree, token):
    """Identity in the forward pass; under differentiation a boundary on the (co)tangent.

    For values whose forward boundary would cost more than it saves (the RK4 stage
    derivatives), but whose cotangent gathers contributions from many consumers in the
    reverse pass. ``token`` as in
    :func:`materialize`.
    """
    if token is None or not isinstance(token, jax.core.Tracer):
        return tree
    return _cotangent_boundary(tree, token)
