"""Independent rollouts of one command, run concurrently on a thread pool.

XLA releases the GIL while a program compiles and while it runs, so the eight rollouts
of ``usvjax reproduce`` (or the controllers of ``usvjax run``) keep every core busy when
each runs on its own thread; Python's share (tracing) still takes turns. Each result is
awaited on its thread, so a reported time is the run's time to its result. The numbers
do not depend on the threads: each run is the same program on the same inputs.
"""

from __future__ import annotations

import functools
import os
import time
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed

import jax

from usvjax.simulation.stability import closed_loop_eigenvalues

__all__ = ["workers", "run_concurrently", "eigenvalues_concurrently"]


def workers(n_runs: int) -> int:
    """Threads for ``n_runs`` runs: one per core, at most one per run
    (``USVJAX_THREADS`` overrides the core count; 1 runs them in turn)."""
    wanted = os.environ.get("USVJAX_THREADS", "")
    n = int(wanted) if wanted.isdigit() and int(wanted) > 0 else os.cpu_count() or 1
    return max(1, min(n, n_runs))


def run_concurrently(
    calls: Sequence[Callable[[], object]],
    on_done: Callable[[int, object, float], None] | None = None,
) -> list:
    """Run every ``calls[i]()`` on a pool of :func:`workers` threads; return the results
    in the calls' order.

    Args:
        calls: functions of no arguments, each returning a pytree of arrays.
        on_done: called on this thread as ``on_done(i, result, seconds)`` when run ``i``
            (0-based) is ready, in the order they finish; None for no call.
    """

    def timed(call):
        t0 = time.perf_counter()
        out = jax.block_until_ready(call())
        return out, time.perf_counter() - t0

    results: list = [None] * len(calls)
    with ThreadPoolExecutor(max_workers=workers(len(calls))) as pool:
        futures = {pool.submit(timed, call): i for i, call in enumerate(calls)}
        for future in as_completed(futures):
            i = futures[future]
            results[i], seconds = future.result()
            if on_done is not None:
                on_done(i, results[i], seconds)
    return results


def eigenvalues_concurrently(cases: Sequence[tuple], model) -> None:
    """The step-size checks' closed-loop eigenvalues of ``cases``, computed on the pool
    before the checks run in order: their Jacobians (one program per controller) then
    compile on every core, and each check reads its eigenvalues back
    (:func:`~usvjax.simulation.stability.closed_loop_eigenvalues` keeps them) or
    computes them again with the compiled program.

    Args:
        cases: ``(controller, trajectory, gains)`` triples.
        model: the vessel the checks linearise.
    """
    run_concurrently([functools.partial(closed_loop_eigenvalues, c, tr, g, model)
                      for c, tr, g in cases])  # fmt: skip
