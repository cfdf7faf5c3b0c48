"""A history run in blocks: one program for every horizon.

A history's length is its shape, so a scan over the whole horizon compiles once per
``t_final``. :func:`run_in_blocks` runs the horizon as blocks of :data:`HISTORY_BLOCK`
periods instead (:meth:`~usvjax.simulation.rollout.Rollout.block`, whose first period
and count are values), called from the host one after another, each from the carry the
one before returned: every horizon runs the same program, and the history has the run's
rows and no more. Each period is the step of :func:`~usvjax.simulation.scan.run_periods`'s
scan: blocks of 64 and of 256 periods give the same bits, and one scan over the horizon the same
numbers to rounding, XLA compiling the two loops apart (``tests/simulation/test_blocks.py``,
docs/performance.md).
"""

from __future__ import annotations

import jax
import numpy as np

from usvjax.backend.compile import call_in_turn, trace_in_turn
from usvjax.simulation.closed_loop import History
from usvjax.vec3 import Vec3

__all__ = ["HISTORY_BLOCK", "carry_like", "index_dtype", "run_in_blocks"]

#: Periods per block: a few milliseconds of work each, so the host's turn between two
#: blocks costs nothing measurable, and a block's rows (a few MB) stay small.
HISTORY_BLOCK = 4096


def _unravel(rows: np.ndarray, record0) -> History:
    """``(N, width)`` rows raveled as ``jax.flatten_util.ravel_pytree`` ravels
    ``record0``, back into its structure with a leading time axis, its Vec3 fields as
    ``(N, 3)`` arrays: NumPy arrays, on the host, where a slice compiles nothing."""
    leaves, treedef = jax.tree_util.tree_flatten(record0)
    columns, at = [], 0
    for leaf in leaves:
        size = int(np.size(leaf))
        part = rows[:, at : at + size].reshape((rows.shape[0], *np.shape(leaf)))
        columns.append(part.astype(leaf.dtype, copy=False))
        at += size
    return jax.tree_util.tree_map(
        lambda v: np.stack(tuple(v), axis=-1) if isinstance(v, Vec3) else v,
        jax.tree_util.tree_unflatten(treedef, columns),
        is_leaf=lambda v: isinstance(v, Vec3),
    )


def index_dtype() -> np.dtype:
    """The dtype of a period's index, and of the counts a block takes: ``jnp.arange``'s
    integers, as the one scan's."""
    return np.dtype(np.int64 if jax.config.jax_enable_x64 else np.int32)


_SHAPES: dict = {}


def carry_like(key, start, *args):
    """Zeros of the structure of ``start(*args)``, the carry a run's first block is
    given (the start's carry takes its place there). Its ``jax.eval_shape`` is kept per
    ``key`` and the arguments' shapes: tracing the start again costs tens of
    milliseconds a run.

    Args:
        key: a hashable name of ``start`` (what else its shapes depend on).
        start: the function that builds the carry at t = 0 from ``args``.
        *args: its arguments.
    """
    leaves, treedef = jax.tree_util.tree_flatten(args)
    avals = tuple((np.shape(x), getattr(x, "dtype", type(x))) for x in leaves)
    full = (key, treedef, avals)
    if full not in _SHAPES:
        if len(_SHAPES) >= 256:
            _SHAPES.clear()
        _SHAPES[full] = trace_in_turn(jax.eval_shape, start, *args)
    return jax.tree_util.tree_map(lambda s: np.zeros(s.shape, s.dtype), _SHAPES[full])


def run_in_blocks(block, args, carry, n_periods: int, size: int = HISTORY_BLOCK, **static):
    """The result and history of ``n_periods`` periods, block by block.

    Args:
        block: a jitted ``block(*args, carry, k0, m, **static) -> (carry, result,
            record0, rows, last)`` of blocks of ``size`` periods
            (:meth:`~usvjax.simulation.rollout.Rollout.block`).
        args: its leading arguments, the same for every block.
        carry: the first block's carry (:func:`carry_like`).
        n_periods: the run's periods (>= 1).
        size: the periods of a block.
        **static: its keyword arguments, the same for every block.

    Returns:
        ``(result, history)``: the last block's result (the run's metrics), and the
        history's ``n_periods + 1`` rows as NumPy arrays.
    """
    if n_periods < 1:
        raise ValueError(f"n_periods must be >= 1, got {n_periods}")
    kind = index_dtype()
    blocks = []
    for k0 in range(0, n_periods, size):
        m = min(size, n_periods - k0)
        values = (*args, carry, np.asarray(k0, kind), np.asarray(m, kind))
        call = call_in_turn if k0 == 0 else _call
        carry, result, record0, rows, last = call(block, *values, **static)
        blocks.append((rows, m))  # read after the last block is dispatched
    rows = np.concatenate([np.asarray(r)[:m] for r, m in blocks] + [np.asarray(last)[None]])
    return result, _unravel(rows, record0)


def _call(fn, *args, **kwargs):
    return fn(*args, **kwargs)
