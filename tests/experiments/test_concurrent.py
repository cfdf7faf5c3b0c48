"""The thread pool of one command's independent rollouts (usvjax/experiments/concurrent.py)."""

import os

import pytest

from usvjax.experiments import concurrent


@pytest.mark.parametrize("n_runs,threads", [(1, 1), (2, 2), (3, 3), (4, 2), (8, 2)])
def test_one_thread_per_core_and_one_per_run_when_one_more(monkeypatch, n_runs, threads):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.delenv("USVJAX_THREADS", raising=False)
    assert concurrent.workers(n_runs) == threads


@pytest.mark.parametrize("wanted,n_runs,threads", [("1", 3, 1), ("1", 2, 1), ("4", 3, 3),
                                                   ("4", 8, 4), ("x", 3, 3)])  # fmt: skip
def test_usvjax_threads_bounds_the_pool(monkeypatch, wanted, n_runs, threads):
    monkeypatch.setattr(os, "cpu_count", lambda: 2)
    monkeypatch.setenv("USVJAX_THREADS", wanted)
    assert concurrent.workers(n_runs) == threads


def test_results_come_back_in_the_calls_order_and_each_is_reported_once():
    import jax.numpy as jnp

    seen = []
    calls = [lambda k=k: jnp.asarray(float(k)) for k in range(5)]
    out = concurrent.run_concurrently(calls, lambda i, res, s: seen.append((i, float(res))))
    assert [float(x) for x in out] == [0.0, 1.0, 2.0, 3.0, 4.0]
    assert sorted(seen) == [(k, float(k)) for k in range(5)]
