"""XLA compiler options for the rollout programs, and ``jit`` with them.

On CPUs with AVX-512, XLA:CPU emits 256-bit vector loops unless told otherwise. The
rollout programs are long chains of elementwise loops over the batch, and 512-bit
loops run them faster: measured on the 2-core AMD EPYC CI machine (C4, SET1, float64,
2 devices, batch 4096), 3.18e6 -> 3.49e6 and 3.39e6 -> 3.74e6 rollout-steps/s in two
side-by-side runs. The option is a preference passed to LLVM, which cannot use vectors
wider than the CPU has; it was measured only on that machine. Other backends get no
options.
"""

from __future__ import annotations

import functools

import jax

__all__ = ["compiler_options", "jit"]


@functools.cache
def compiler_options() -> dict:
    """The options :func:`jit` passes to XLA for the default backend."""
    if jax.default_backend() == "cpu":
        return {"xla_cpu_prefer_vector_width": 512}
    return {}


def jit(fn, **kwargs):
    """``jax.jit(fn, **kwargs)`` with :func:`compiler_options`."""
    return jax.jit(fn, compiler_options=compiler_options() or None, **kwargs)
