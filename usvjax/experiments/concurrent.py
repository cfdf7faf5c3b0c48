"""Independent rollouts of one command, run concurrently on a thread pool.

XLA releases the GIL while a program compiles and while it runs, so the eight rollouts
of ``usvjax reproduce`` (or the controllers of ``usvjax run``) keep every core busy when
each runs on its own thread; Python's share (tracing) still takes turns, a whole
program at a time (:func:`~usvjax.backend.compile.call_in_turn`), so that the first
program reaches XLA while the next is traced. Each result is awaited on its thread, so a
reported time is the run's time to its result. The numbers do not depend on the threads:
each run is the same program on the same inputs.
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
    """Threads for ``n_runs`` runs: one per core, at most one per run, and one per run
    where the runs are one more than the cores (``USVJAX_THREADS=N``: at most N; 1 runs
    them in turn).

    Why one more: a run traces on the GIL, then reads or compiles and runs its program
    in XLA without it. On one thread too few, the last run waits for a whole run to end
    while the cores are not both busy (``usvjax run``'s three controllers on two cores:
    ``docs/performance.md``); with more runs the pool stays busy anyway.
    """
    wanted = os.environ.get("USVJAX_THREADS", "")
    if wanted.isdigit() and int(wanted) > 0:
        return max(1, min(int(wanted), n_runs))
    cores = os.cpu_count() or 1
    return n_runs if n_runs == cores + 1 else max(1, min(cores, n_runs))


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
