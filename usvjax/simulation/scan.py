"""The scan every mode shares (:mod:`usvjax.simulation.modes`): the periods of a rollout
in one ``lax.scan``, the divergence guard (a non-finite state or an error past the
threshold freezes the state and records the time: divergence as data), the optional
checkpointing, and one program for every horizon of a metrics-only run."""

from __future__ import annotations

import functools

import jax
import jax.flatten_util
import jax.numpy as jnp
from jax.ad_checkpoint import checkpoint_name

from usvjax.backend.carry import batched_like
from usvjax.simulation.closed_loop import ClosedLoop, LoopState
from usvjax.simulation.metrics import init_accumulator
from usvjax.simulation.modes import Options

__all__ = ["run_periods"]

_GUARD_FLAG = "usvjax_guard_flag"


def _checkpointed(step):
    """``jax.checkpoint(step)``, saving the guard's flag with the carry.

    The reverse pass needs the flag for every leaf's select, and recomputing it means
    recomputing the next state and testing every leaf for finiteness, for the price of
    one stored bool per rollout and step.
    """
    policy = jax.checkpoint_policies.save_only_these_names(_GUARD_FLAG)
    return jax.checkpoint(step, policy=policy)


def _finite_tree(tree):
    leaves = jax.tree_util.tree_leaves(tree)
    return functools.reduce(jnp.logical_and, [jnp.all(jnp.isfinite(x)) for x in leaves])


def _guard(y, y_next, e, t, t_next, diverged, t_div, threshold, ctx):
    """Freeze the state and record the time at the first non-finite state or |e| > threshold."""
    err_bad = functools.reduce(
        jnp.logical_or, [(jnp.abs(c) > threshold) | ~jnp.isfinite(c) for c in e]
    )
    # Shared: every leaf's select (and in reverse mode its cotangent's) reads the flag.
    err_bad, bad = ctx.share((err_bad, err_bad | ~_finite_tree(y_next)))
    bad = checkpoint_name(bad, _GUARD_FLAG)  # saved by _checkpointed
    first = bad & ~diverged
    t_div = jnp.where(first, jnp.where(err_bad, t, t_next), t_div)
    diverged = diverged | bad
    y_next = jax.tree_util.tree_map(lambda a, b: jnp.where(diverged, b, a), y_next, y)
    return y_next, diverged, t_div


def run_periods(mode, loop: ClosedLoop, y0: LoopState, dt, n_periods: int, opts: Options):
    """The scan every mode shares: ``n_periods`` periods of ``mode``, guarded.

    With ``opts.chunk``, ``n_periods`` is a traced value: a loop of
    ``ceil(n_periods / chunk)`` scans of ``chunk`` periods each, a period past the horizon
    leaving the carry as it is, so one program serves every horizon (forward mode only:
    the loop's trip count is a value). A history then has ``opts.capacity + 1`` rows, its
    shape: row ``n_periods`` is the record at the end and the rows after it are padding
    (:func:`usvjax.simulation.simulate.simulate` cuts them off).

    Returns:
        ``((accumulator, record at 0, record at the end, diverged, t_diverged), history)``
        with ``history`` the stacked records (None unless ``opts.history``).
    """
    y0 = mode.prepare(loop, y0)
    out0 = mode.start(loop.at_period(0), y0, opts.dtype)
    acc0 = init_accumulator(out0, opts.dtype)

    unravel = None

    def step(carry, k):
        nonlocal unravel
        y, acc, diverged, t_div = carry
        y_next, acc, e, t, t_next, rec = mode.period(loop.at_period(k), y, acc, k, dt, opts)
        y_next, diverged, t_div = _guard(
            y, y_next, e, t, t_next, diverged, t_div, opts.threshold, loop.context(t)
        )
        if not opts.history:
            return (y_next, acc, diverged, t_div), None
        # One row per period, not one write per recorded scalar: on XLA:CPU each of the
        # record's ~30 leaves would be a dynamic-update-slice of its own every step.
        row, unravel = jax.flatten_util.ravel_pytree(rec)
        return (y_next, acc, diverged, t_div), row

    if opts.checkpoint:
        step = _checkpointed(step)
    carry0 = (y0, acc0, jnp.zeros((), bool), jnp.full((), jnp.nan, opts.dtype))
    if not loop.single:  # perhaps under vmap: batch the body once (usvjax.backend.carry)
        carry0 = batched_like(carry0, y0)
    if opts.chunk is None:
        (y_n, acc, diverged, t_div), recs = jax.lax.scan(step, carry0, jnp.arange(n_periods))
    elif opts.history:
        # a record of every period has the structure of the record at t = 0
        row0, unravel = jax.flatten_util.ravel_pytree(out0)
        rows = jnp.zeros((opts.capacity + 1, row0.size), row0.dtype)
        (y_n, acc, diverged, t_div), rows = _traced_history(step, carry0, rows, n_periods,
                                                            opts.chunk)  # fmt: skip
    else:
        (y_n, acc, diverged, t_div), recs = _traced_horizon(step, carry0, n_periods, opts.chunk)
    if opts.history and opts.chunk is None:
        recs = jax.vmap(unravel)(recs)
    t_n = jnp.asarray(n_periods, opts.dtype) * mode.period_length(dt)
    out_n = mode.finish(loop.at_period(n_periods), y_n, t_n)
    if not opts.history:
        return (acc, out0, out_n, diverged, t_div), None
    if opts.chunk is None:
        return (acc, out0, out_n, diverged, t_div), _append(recs, out_n)
    # the record at the end in row n_periods, after the run's
    last = jax.flatten_util.ravel_pytree(out_n)[0]
    rows = jax.lax.dynamic_update_slice_in_dim(rows, last[None], n_periods, 0)
    return (acc, out0, out_n, diverged, t_div), jax.vmap(unravel)(rows)


def _traced_horizon(step, carry0, n_periods, chunk: int):
    """``n_periods`` (traced) applications of ``step`` (:func:`run_periods`): whole chunks
    as plain scans, then one chunk whose periods past the horizon leave the carry as it
    is (a select per leaf in that chunk only)."""

    def plain(i, carry):
        return jax.lax.scan(step, carry, i * chunk + jnp.arange(chunk))[0]

    def masked(carry, k):
        new, _ = step(carry, k)
        active = k < n_periods
        return jax.tree_util.tree_map(lambda a, b: jnp.where(active, a, b), new, carry), None

    whole = n_periods // chunk
    carry = jax.lax.fori_loop(0, whole, plain, carry0)
    return jax.lax.scan(masked, carry, whole * chunk + jnp.arange(chunk))[0], None


def _traced_history(step, carry0, rows, n_periods, chunk: int):
    """``n_periods`` (traced) applications of ``step`` (:func:`run_periods`), their
    records written into ``rows`` one chunk at a time; the periods past the horizon, in
    the last chunk, leave the carry as it is and write rows past it."""

    def masked(carry, k):
        new, row = step(carry, k)
        active = k < n_periods
        return jax.tree_util.tree_map(lambda a, b: jnp.where(active, a, b), new, carry), row

    def one_chunk(i, state):
        carry, rows = state
        carry, block = jax.lax.scan(masked, carry, i * chunk + jnp.arange(chunk))
        return carry, jax.lax.dynamic_update_slice_in_dim(rows, block, i * chunk, 0)

    trips = (n_periods + chunk - 1) // chunk
    return jax.lax.fori_loop(0, trips, one_chunk, (carry0, rows))


def _append(outs, last):
    return jax.tree_util.tree_map(
        lambda a, b: jnp.concatenate([a, jnp.asarray(b)[None]]), outs, last
    )
