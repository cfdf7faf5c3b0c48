"""Many rollouts at once: ``vmap`` evaluated block by block, and the batch split over
devices. Every batched program of usvjax (sweeps, path sweeps, tuning losses) is built
from these two wrappers, in that order: :func:`batch_rollouts` inside,
:func:`shard_batch` outside.

Why blocks: a block's working set (a few hundred ``(block,)`` float64 arrays per step)
then stays in a core's L2 cache, where one ``vmap`` over a large batch streams through
memory at every step (the block-size measurements are in ``benchmarks/README.md``).
Why ``shard_map``: each device compiles the very program one device would run on its
share, so the results are bitwise independent of the device count.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding
from jax.sharding import PartitionSpec as P

from usvjax.backend.context import devices_for

__all__ = [
    "batch_rollouts", "default_block_size", "shared_wave_frequencies", "BLOCK_SIZE",
    "shard_batch", "batch_mesh", "batch_shardings",
]  # fmt: skip

#: Rollouts advanced together by :func:`batch_rollouts`.
BLOCK_SIZE = 256


def default_block_size(backend: str | None = None) -> int | None:
    """:data:`BLOCK_SIZE` on XLA:CPU; None (one ``vmap`` over the batch) elsewhere.

    A GPU or TPU wants the whole batch in one kernel: blocks would run one after another.

    Args:
        backend: a JAX platform name, or None for JAX's default backend.
    """
    return BLOCK_SIZE if devices_for(backend) == "cpu" else None


def _leaf_axes(arg, ax) -> list:
    """Per leaf of ``arg``, its axis (0 or None) from ``ax``: 0, None, or a pytree prefix
    of ``arg`` with 0 or None leaves (as ``jax.vmap`` takes them)."""
    n = len(jax.tree_util.tree_leaves(arg))
    if ax is None or (isinstance(ax, int) and not isinstance(ax, bool)):
        if ax not in (0, None):
            raise ValueError(f"batch_rollouts supports in_axes of 0 or None, got {ax!r}")
        return [ax] * n
    per = jax.tree_util.tree_map(
        lambda a, sub: [a] * len(jax.tree_util.tree_leaves(sub)), ax, arg,
        is_leaf=lambda x: x is None,
    )  # fmt: skip
    axes = [a for group in jax.tree_util.tree_leaves(per, is_leaf=lambda x: isinstance(x, list))
            for a in group]  # fmt: skip
    if len(axes) != n or any(a not in (0, None) for a in axes):
        raise ValueError(f"batch_rollouts supports in_axes of 0 or None per leaf, got {ax!r}")
    return axes


def batch_rollouts(
    fn: Callable, in_axes: Sequence, block_size: int | None = BLOCK_SIZE
) -> Callable:
    """``jax.vmap(fn, in_axes)`` evaluated block by block (``lax.map`` over blocks).

    Same results as the plain ``vmap`` (each rollout is independent); for a batch larger
    than ``block_size`` the batch is padded (with copies of its last member, dropped
    again) to whole blocks. Each ``in_axes`` entry is 0, None, or a pytree prefix of its
    argument with 0 or None leaves (a batch of seas sharing their wave frequencies:
    ``DisturbanceParams`` axes with ``waves.omega`` None); outputs are batched on axis 0.

    Args:
        fn: the function of one rollout.
        in_axes: per argument, 0 (batched on axis 0), None (shared) or a pytree of them.
        block_size: rollouts per block, > 0; None for one plain ``vmap``
            (:func:`default_block_size` picks per backend).
    """
    if block_size is not None and not (isinstance(block_size, int) and block_size > 0):
        raise ValueError(f"block_size must be a positive integer or None, got {block_size!r}")
    for ax in in_axes:
        if not (ax is None or ax == 0 or not isinstance(ax, (int, float, str))):
            raise ValueError(f"batch_rollouts supports in_axes of 0 or None, got {in_axes!r}")
    vf = jax.vmap(fn, in_axes=tuple(in_axes))

    def run(*args):
        flat = [jax.tree_util.tree_flatten(a) for a in args]
        axes = [_leaf_axes(a, ax) for a, ax in zip(args, in_axes, strict=True)]
        mapped = [x for (leaves, _), ax in zip(flat, axes, strict=True)
                  for x, a in zip(leaves, ax, strict=True) if a == 0]  # fmt: skip
        n = mapped[0].shape[0]
        if block_size is None or n <= block_size:
            return vf(*args)
        n_blocks = -(-n // block_size)
        pad = n_blocks * block_size - n

        def to_blocks(a):
            if pad:
                a = jnp.concatenate([a, jnp.repeat(a[-1:], pad, axis=0)])
            return a.reshape((n_blocks, block_size) + a.shape[1:])

        def one_block(blocks):
            it = iter(blocks)
            full = [
                jax.tree_util.tree_unflatten(
                    tree, [next(it) if a == 0 else x for x, a in zip(leaves, ax, strict=True)]
                )
                for (leaves, tree), ax in zip(flat, axes, strict=True)
            ]
            return vf(*full)

        out = jax.lax.map(one_block, [to_blocks(x) for x in mapped])
        return jax.tree_util.tree_map(
            lambda o: o.reshape((n_blocks * block_size,) + o.shape[2:])[:n], out
        )

    return run


def batch_mesh(devices=None) -> Mesh:
    """A one-axis mesh named ``"batch"`` over ``devices`` (default: the local devices)."""
    return Mesh(np.array(jax.local_devices() if devices is None else list(devices)), ("batch",))


def _specs(in_axes):
    # per argument: PartitionSpec("batch") where batched (0), P() where shared (None)
    return tuple(
        jax.tree_util.tree_map(
            lambda a: P() if a is None else P("batch"), ax, is_leaf=lambda a: a is None
        )  # fmt: skip
        for ax in in_axes
    )


def shard_batch(fn: Callable, in_axes: Sequence, mesh: Mesh) -> Callable:
    """``fn`` (batched on axis 0 of its ``in_axes``-0 arguments) with the batch split
    evenly over the devices of ``mesh`` (``shard_map``); outputs batched on axis 0.

    The batch must be a whole multiple of the device count (pad it, as the sweeps do).

    Args:
        fn: a batched function (:func:`batch_rollouts`, or a ``vmap``).
        in_axes: per argument, 0, None or a pytree prefix of them, as ``fn`` takes them.
        mesh: :func:`batch_mesh`.
    """
    return jax.shard_map(fn, mesh=mesh, in_specs=_specs(in_axes), out_specs=P("batch"),
                         check_vma=False)  # fmt: skip


def batch_shardings(in_axes: Sequence, mesh: Mesh):
    """``(in_shardings, out_sharding)`` for ``jax.jit`` of a :func:`shard_batch` program.

    Args:
        in_axes: as for :func:`shard_batch`.
        mesh: the same mesh.
    """
    named = lambda spec: NamedSharding(mesh, spec)  # noqa: E731
    ins = tuple(jax.tree_util.tree_map(named, spec, is_leaf=lambda x: isinstance(x, P))
                for spec in _specs(in_axes))  # fmt: skip
    return ins, named(P("batch"))


def shared_wave_frequencies(dists):
    """``(dists, in_axes)`` for a batch of disturbances (leading axis = member): where
    every member's wave frequencies are equal (as the variation model draws them,
    :mod:`usvjax.elements.sea_variation`), ``dists`` with one row of them and ``in_axes`` 0 on
    every leaf but that row's None; else ``dists`` unchanged and ``in_axes`` 0.

    The sines and cosines of ``w_i t`` are then computed once per evaluation for the
    whole batch instead of once per member (benchmarks/README.md, "a sweep at sea").

    Args:
        dists: a batched :class:`~usvjax.elements.plant.DisturbanceParams` with concrete
            (not traced) arrays.
    """
    waves = dists.waves
    if waves is None or isinstance(waves.omega, jax.core.Tracer):
        return dists, 0
    omega = np.asarray(waves.omega)
    if omega.ndim != 2 or not np.all(omega == omega[:1]):
        return dists, 0
    axes = jax.tree_util.tree_map(lambda _: 0, dists)
    axes = axes._replace(waves=axes.waves._replace(omega=None))
    return dists._replace(waves=waves._replace(omega=jnp.asarray(omega[0]))), axes
