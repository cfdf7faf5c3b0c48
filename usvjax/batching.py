"""Many rollouts at once: ``vmap`` evaluated block by block.

Why blocks: a block's working set (a few hundred ``(block,)`` float64 arrays per step)
then stays in a core's L2 cache, where one ``vmap`` over a large batch streams through
memory at every step (the block-size measurements are in ``benchmarks/README.md``).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp

from usvjax.backend.context import devices_for

__all__ = ["batch_rollouts", "default_block_size", "BLOCK_SIZE"]

#: Rollouts advanced together by :func:`batch_rollouts`.
BLOCK_SIZE = 256


def default_block_size(backend: str | None = None) -> int | None:
    """:data:`BLOCK_SIZE` on XLA:CPU; None (one ``vmap`` over the batch) elsewhere.

    A GPU or TPU wants the whole batch in one kernel: blocks would run one after another.

    Args:
        backend: a JAX platform name, or None for JAX's default backend.
    """
    return BLOCK_SIZE if devices_for(backend) == "cpu" else None


def batch_rollouts(
    fn: Callable, in_axes: Sequence[int | None], block_size: int | None = BLOCK_SIZE
) -> Callable:
    """``jax.vmap(fn, in_axes)`` evaluated block by block (``lax.map`` over blocks).

    Same results as the plain ``vmap`` (each rollout is independent); for a batch larger
    than ``block_size`` the batch is padded (with copies of its last member, dropped
    again) to whole blocks. ``in_axes`` entries must be 0 or None; outputs are batched
    on axis 0.

    Args:
        fn: the function of one rollout.
        in_axes: per argument, 0 (batched on axis 0) or None (shared).
        block_size: rollouts per block, > 0; None for one plain ``vmap``
            (:func:`default_block_size` picks per backend).
    """
    if block_size is not None and not (isinstance(block_size, int) and block_size > 0):
        raise ValueError(f"block_size must be a positive integer or None, got {block_size!r}")
    if any(a not in (0, None) for a in in_axes):
        raise ValueError(f"batch_rollouts supports in_axes of 0 or None, got {in_axes!r}")
    vf = jax.vmap(fn, in_axes=in_axes)

    def run(*args):
        mapped = [a for a, ax in zip(args, in_axes, strict=True) if ax == 0]
        n = jax.tree_util.tree_leaves(mapped)[0].shape[0]
        if block_size is None or n <= block_size:
            return vf(*args)
        n_blocks = -(-n // block_size)
        pad = n_blocks * block_size - n

        def to_blocks(a):
            if pad:
                a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)])
            return a.reshape((n_blocks, block_size) + a.shape[1:])

        blocked = [
            jax.tree_util.tree_map(to_blocks, a) if ax == 0 else None
            for a, ax in zip(args, in_axes, strict=True)
        ]

        def one_block(xs):
            full = [x if ax == 0 else a for a, x, ax in zip(args, xs, in_axes, strict=True)]
            return vf(*full)

        out = jax.lax.map(one_block, blocked)
        return jax.tree_util.tree_map(
            lambda o: o.reshape((n_blocks * block_size,) + o.shape[2:])[:n], out
        )

    return run
