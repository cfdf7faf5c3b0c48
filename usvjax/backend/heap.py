"""Python's cyclic garbage collector, set for a process that traces programs.

Tracing and lowering a program allocates many short-lived objects (jaxpr equations,
MLIR operations), so the collector's youngest generation fills every 700 allocations,
and its older collections walk every object JAX's import left alive (some 150,000),
none of which is garbage. :func:`settle_heap` moves the objects alive when it is called
into the permanent generation (``gc.freeze``), which no collection walks, and collects
the youngest generation less often. Reference counting still frees every acyclic object
at once; only cycles wait longer. Numbers never depend on it.

The ``usvjax`` command, which owns its process, calls it once its imports are done, and
so do ``usvjax bench``'s child processes and the test suite's ``conftest.py``; importing
usvjax never does, as a library leaves its caller's collector alone. A notebook or
script that traces many programs asks for it in one line, ``usvjax.settle_heap()``, as
the notebooks do. The figures are in ``docs/performance.md`` ("What a process pays
before its first line").
"""

from __future__ import annotations

import gc

__all__ = ["settle_heap"]

# allocations between collections of generation 0, and collections of one generation
# between collections of the next; CPython's defaults are (700, 10, 10)
_THRESHOLDS = (20_000, 20, 100)


def settle_heap() -> None:
    """Freeze the objects alive now and collect the young generation less often.

    Python's collector for this whole process: call it once, after the imports (what
    is alive then is frozen), in a process that traces many programs, such as a
    notebook's kernel. The thresholds stay until ``gc.set_threshold`` is called again.
    """
    gc.freeze()
    gc.set_threshold(*_THRESHOLDS)
