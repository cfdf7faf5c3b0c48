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

__all__ = ["run_periods", "run_block", "start_carry"]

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


def _start(mode, loop: ClosedLoop, y0: LoopState, opts: Options):
    """The scan's carry at t = 0 and the record there."""
    y0 = mode.prepare(loop, y0)
    out0 = mode.start(loop.at_period(0), y0, opts.dtype)
    carry0 = (y0, init_accumulator(out0, opts.dtype), jnp.zeros((), bool),
              jnp.full((), jnp.nan, opts.dtype))  # fmt: skip
    if not loop.single:  # perhaps under vmap: batch the body once (usvjax.backend.carry)
        carry0 = batched_like(carry0, y0)
    return carry0, out0


def start_carry(mode, loop: ClosedLoop, y0: LoopState, opts: Options):
    """The carry of :func:`run_block` at t = 0."""
    return _start(mode, loop, y0, opts)[0]


def _stepper(mode, loop: ClosedLoop, dt, opts: Options):
    """One period of the scan, guarded: ``(carry, k) -> (carry, row)``, the row the
    period's record raveled (None without a history)."""

    def step(carry, k):
        y, acc, diverged, t_div = carry
        y_next, acc, e, t, t_next, rec = mode.period(loop.at_period(k), y, acc, k, dt, opts)
        y_next, diverged, t_div = _guard(
            y, y_next, e, t, t_next, diverged, t_div, opts.threshold, loop.context(t)
        )
        if not opts.history:
            return (y_next, acc, diverged, t_div), None
        # One row per period, not one write per recorded scalar: on XLA:CPU each of the
        # record's ~30 leaves would be a dynamic-update-slice of its own every step.
        return (y_next, acc, diverged, t_div), jax.flatten_util.ravel_pytree(rec)[0]

    return _checkpointed(step) if opts.checkpoint else step


def _end(mode, loop: ClosedLoop, carry, out0, n_periods, dt, opts: Options):
    """``(accumulator, record at 0, record at the end, diverged, t_diverged)`` of a
    carry after ``n_periods`` periods."""
    y_n, acc, diverged, t_div = carry
    t_n = jnp.asarray(n_periods, opts.dtype) * mode.period_length(dt)
    out_n = mode.finish(loop.at_period(n_periods), y_n, t_n)
    return acc, out0, out_n, diverged, t_div


def run_periods(mode, loop: ClosedLoop, y0: LoopState, dt, n_periods: int, opts: Options):
    """The scan every mode shares: ``n_periods`` periods of ``mode``, guarded.

    With ``opts.chunk`` (metrics only), ``n_periods`` is a traced value: a loop of
    ``ceil(n_periods / chunk)`` scans of ``chunk`` periods each, a period past the horizon
    leaving the carry as it is, so one program serves every horizon (forward mode only:
    the loop's trip count is a value). A history's horizon is a value in
    :func:`run_block`.

    Returns:
        ``((accumulator, record at 0, record at the end, diverged, t_diverged), history)``
        with ``history`` the stacked records (None unless ``opts.history``).
    """
    carry0, out0 = _start(mode, loop, y0, opts)
    step = _stepper(mode, loop, dt, opts)
    if opts.chunk is None:
        carry, rows = jax.lax.scan(step, carry0, jnp.arange(n_periods))
    else:
        carry, rows = _traced_horizon(step, carry0, n_periods, opts.chunk)
    raw = _end(mode, loop, carry, out0, n_periods, dt, opts)
    if not opts.history:
        return raw, None
    # a record of every period has the structure of the record at t = 0
    unravel = jax.flatten_util.ravel_pytree(out0)[1]
    last = jax.flatten_util.ravel_pytree(raw[2])[0][None]
    return raw, jax.vmap(unravel)(jnp.concatenate([rows, last]))


def run_block(mode, loop: ClosedLoop, y0: LoopState, dt, carry, k0, m, size: int,
              opts: Options):  # fmt: skip
    """Periods ``k0 .. k0 + m - 1`` of :func:`run_periods`'s scan, ``m <= size`` a value:
    a history in blocks, called from the host, so that one program serves every horizon
    with no row past it (:func:`usvjax.simulation.blocks.run_in_blocks`).

    Args:
        mode, loop, y0, dt, opts: as in :func:`run_periods` (``opts.history`` true).
        carry: the carry the previous block returned; at ``k0 = 0`` any value of its
            structure, the start's carry taking its place.
        k0, m: the first period and the number of periods (traced integers).
        size: the block's rows.

    Returns:
        ``(carry, raw, rows, last)``: the carry after period ``k0 + m - 1``, the raw
        metrics of the run up to it (``run_periods``'s first element), the ``(size,
        width)`` raveled records of the block's periods (the first ``m`` are the run's),
        and the raveled record at ``k0 + m``.
    """
    carry0, out0 = _start(mode, loop, y0, opts)
    carry = jax.tree_util.tree_map(lambda a, b: jnp.where(k0 == 0, a, b), carry0, carry)
    step = _stepper(mode, loop, dt, opts)
    row0 = jax.flatten_util.ravel_pytree(out0)[0]

    def period(i, state):
        carry, rows = state
        carry, row = step(carry, k0 + i)
        # as lax.scan writes its outputs: the index is >= 0, so no select wraps it
        rows = jax.lax.dynamic_update_index_in_dim(rows, row, i, 0, allow_negative_indices=False)
        return carry, rows

    rows = jnp.zeros((size, row0.size), row0.dtype)
    carry, rows = jax.lax.fori_loop(0, m, period, (carry, rows))
    raw = _end(mode, loop, carry, out0, k0 + m, dt, opts)
    return carry, raw, rows, jax.flatten_util.ravel_pytree(raw[2])[0]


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
