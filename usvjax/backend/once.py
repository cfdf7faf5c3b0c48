"""A closed loop's evaluations, each traced once per rollout (:func:`traced_once`), and
functions traced once per argument shapes for a whole process (:func:`one_call`).

A rollout evaluates its closed loop in several places: continuous mode its right-hand
side at t = 0 (the first record), for the shape of its record, in RK4's stages inside
the scan and at the end; sampled mode its law and record at the first sample, at each
sample and at the end, and the plant's right-hand side in the substeps. Written out,
each place traces and lowers the law, the vessel and every element again, and a run
whose program is in the persistent cache spends most of its seconds there. As one
``jax.jit`` function per evaluation, each is traced once for its argument shapes and
called where it is used. XLA inlines the calls before it optimises, so the compiled
program computes the same operations: metrics and histories are bitwise those of the
written-out copies, and a gradient equal to its last bits, the cotangent of an array a
function captures being summed inside each call and then over the calls
(``tests/backend/test_once.py``).
"""

from __future__ import annotations

from collections.abc import Callable

import jax

__all__ = ["one_call", "traced_once"]


def traced_once(make: Callable, names: tuple[str, ...]) -> dict[str, Callable]:
    """``{name: jit(lambda state, *args: getattr(make(state), name)(*args))}``.

    The functions close over the arrays ``make`` captures (a rollout's gains, vessels
    and elements, tracers of the rollout being traced): they belong to that trace.

    Args:
        make: ``make(state)``, the object whose methods are evaluated, given the part of
            it that changes from call to call (a period's measurement noise), which is
            an argument of every function.
        names: the methods.
    """

    def evaluation(name):
        return jax.jit(lambda state, *args: getattr(make(state), name)(*args))

    return {name: evaluation(name) for name in names}


def one_call(fn: Callable) -> Callable:
    """``fn`` kept one call in the jaxpr wherever it is used: ``jax.jit(fn)``.

    For a pure function of its arguments (no captured arrays) that a rollout evaluates
    in many places and that many programs of one process share, such as the RBF
    features (26)-(27): ``jit``'s trace cache traces it once per argument shapes and
    dtypes, and ``vmap``, differentiation and lowering walk the one inner jaxpr once
    per transformation instead of once per use. XLA inlines the calls before it
    optimises, so the compiled program computes the same operations.

    Args:
        fn: a function of arrays and pytrees of arrays only.
    """
    return jax.jit(fn)
