"""XLA compiler options for the rollout programs, and ``jit`` with them.

On CPUs with AVX-512, XLA:CPU emits 256-bit vector loops unless told otherwise. The
rollout programs are long chains of elementwise loops over the batch, and 512-bit
loops run them faster (``benchmarks/README.md``). The option is a preference passed to
LLVM, which cannot use vectors wider than the CPU has. Other backends get no options.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax

__all__ = ["compiler_options", "jit"]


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
