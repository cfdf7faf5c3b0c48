"""The XLA:CPU runtime option usvjax sets before JAX starts its CPU client.

XLA:CPU runs a compiled program as a sequence of kernels ("thunks"), one per fusion, and
a ``while`` loop (``lax.scan``) as a thunk that calls its body's thunks once per trip.
A single rollout's step is a few hundred small scalar kernels, so the dispatch between
them, not the arithmetic, sets its speed. XLA:CPU emits a loop whose body moves fewer
than ``xla_cpu_small_while_loop_byte_threshold`` bytes per trip as one kernel instead
(default 1,024 bytes, which no rollout meets).
:data:`SMALL_LOOP_BYTES` raises it so that an unbatched or small-batch forward rollout
becomes one kernel (docs/performance.md, ``benchmarks/single_rollout.py --vary
small-loop``), while a batched loop (blocks of 256 rollouts, hundreds of kilobytes a
trip) and the reverse pass of a gradient (its residual stacks) stay thunk-granular,
where a larger threshold lengthens their compilation for nothing the forward path needs.

The option is a process-wide setting read when the CPU client starts, so it travels in
``XLA_FLAGS`` (which JAX also hashes into its compilation-cache keys): child processes
inherit it. The user's own ``--xla_backend_extra_options`` stands, and
``USVJAX_XLA_DEFAULTS=0`` leaves ``XLA_FLAGS`` alone. The numbers change by rounding
only (the same operations, fused differently): MIAC to a few ulp.
"""

from __future__ import annotations

import os

__all__ = ["SMALL_LOOP_BYTES", "backends_started", "configure_xla_cpu", "small_loop_flag"]

#: Bytes per trip under which XLA:CPU compiles a loop as one kernel. 32 KiB takes in a
#: C4 rollout's forward loop and leaves out a block of 256 batched rollouts and a
#: gradient's reverse loop (from 64 KiB on, the C4 gradient compiles markedly longer).
SMALL_LOOP_BYTES = 32768

_EXTRA = "--xla_backend_extra_options"


def small_loop_flag(nbytes: int = SMALL_LOOP_BYTES) -> str:
    """The ``XLA_FLAGS`` entry that sets the small-loop threshold to ``nbytes``."""
    return f"{_EXTRA}=xla_cpu_small_while_loop_byte_threshold={int(nbytes)}"


def backends_started() -> bool:
    """Whether JAX's backends run in this process: a setting read when a client starts
    (``XLA_FLAGS``, the CPU device count) no longer takes effect. The one place usvjax
    asks JAX's private ``xla_bridge``, which has no public equivalent."""
    from jax._src import xla_bridge

    return xla_bridge.backends_are_initialized()


def configure_xla_cpu(environ=None) -> bool:
    """Add :func:`small_loop_flag` to ``XLA_FLAGS`` unless the user chose; True if added.

    Nothing is added where ``USVJAX_XLA_DEFAULTS`` is ``0``, where ``XLA_FLAGS`` already
    has backend extra options, or where JAX's backends have started in this process
    (the running client would not read it).

    Args:
        environ: the environment to edit (default ``os.environ``).
    """
    env = os.environ if environ is None else environ
    if env.get("USVJAX_XLA_DEFAULTS", "1").strip() == "0":
        return False
    flags = env.get("XLA_FLAGS", "")
    if _EXTRA in flags:
        return False
    if environ is None and backends_started():
        return False
    env["XLA_FLAGS"] = f"{flags} {small_loop_flag()}".strip()
    return True
