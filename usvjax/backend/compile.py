"""XLA compiler options for the rollout programs, ``jit`` with them, and
:func:`call_in_turn`, which lets one thread at a time trace.

On CPUs with AVX-512, XLA:CPU emits 256-bit vector loops unless told otherwise. The
rollout programs are long chains of elementwise loops over the batch, and 512-bit
loops run them faster (``benchmarks/README.md``). The option is a preference passed to
LLVM, which cannot use vectors wider than the CPU has. Other backends get no options.
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable

import jax

__all__ = ["compiler_options", "jit", "call_in_turn", "trace_in_turn"]


@functools.cache
def compiler_options() -> dict:
    """The options :func:`jit` passes to XLA for the default backend."""
    if jax.default_backend() == "cpu":
        return {"xla_cpu_prefer_vector_width": 512}
    return {}


def jit(fn: Callable, **kwargs) -> Callable:
    """``jax.jit(fn, **kwargs)`` with :func:`compiler_options`.

    Args:
        fn: the function.
        **kwargs: passed to :func:`jax.jit`.
    """
    return jax.jit(fn, compiler_options=compiler_options() or None, **kwargs)


# reentrant: whatever a tracing calls may take its turn again on the same thread
_TRACING = threading.RLock()


def trace_in_turn(fn, *args):
    """``fn(*args)`` for a function that traces (``jax.eval_shape``), in turn with the
    tracing of :func:`call_in_turn`.

    Args:
        fn: the function.
        *args: its arguments.
    """
    with _TRACING:
        return fn(*args)


def call_in_turn(fn, *args, **kwargs):
    """``fn(*args, **kwargs)`` for a :func:`jit` function, its tracing and lowering taken in turn.

    Tracing and lowering are Python, so threads that trace at once only share the GIL
    and all reach XLA late; under one lock the first program goes to XLA (a cache read or
    a compilation, then its run, neither of which holds the GIL) while the next is
    traced. The call then finds the compiled program in ``fn``'s cache: nothing is
    traced or compiled twice. Arguments that are themselves traced (``fn`` called inside
    another transformation) go straight to ``fn``.

    Args:
        fn: a jitted function (:func:`jit`).
        *args, **kwargs: its arguments.
    """
    if any(isinstance(x, jax.core.Tracer) for x in jax.tree_util.tree_leaves((args, kwargs))):
        return fn(*args, **kwargs)
    with _TRACING:
        lowered = fn.lower(*args, **kwargs)
    lowered.compile()
    return fn(*args, **kwargs)
