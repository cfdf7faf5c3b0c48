"""Test-wide settings: float64, and one persistent XLA compilation cache per test run.

Tests compare numbers in float64 (the library never flips this flag). Many tests build
the same rollout afresh (a new Python function each time), which ``jax.jit`` compiles
again; JAX's persistent compilation cache makes each distinct program compile once per
run, shared by both xdist workers, by the processes the tests start (the CLI, the
benchmarks, the notebooks' kernels: JAX reads the same settings from the environment) and,
in CI, by the fast and the slow set. Results do not depend on it:
``tests/backend/test_compile_cache.py`` runs one program with and without it. The cache
lives in ``USVJAX_TEST_JAX_CACHE`` (``.ci/run`` points it at a fresh folder), else in
``.pytest_cache/jax`` of the checkout.

A test process traces hundreds of programs and owns its process, as the ``usvjax``
command does, so it sets the garbage collector for tracing the same way
(:func:`usvjax.backend.heap.settle_heap`, once its imports are done and again after
collection): Python's defaults
spent about a tenth of the fast suite in the collector (``docs/testing.md``).
"""

import os
from pathlib import Path

import jax
import pytest

from usvjax.backend.cache import xla_caches
from usvjax.backend.heap import settle_heap

jax.config.update("jax_enable_x64", True)

_cache = os.environ.get("USVJAX_TEST_JAX_CACHE") or str(
    Path(__file__).resolve().parent / ".pytest_cache" / "jax"
)
_settings = {
    "jax_compilation_cache_dir": _cache,
    # every program, however quick to compile: the test suite compiles hundreds of them
    "jax_persistent_cache_min_compile_time_secs": 0,
    "jax_persistent_cache_min_entry_size_bytes": 0,
    # as the command line sets it: the processes the tests start read the same entries,
    # and (without a GPU plugin) the folder's path is not in the keys
    "jax_persistent_cache_enable_xla_caches": xla_caches(),
}
for _name, _value in _settings.items():
    jax.config.update(_name, _value)
    os.environ[_name.upper()] = str(_value)  # inherited by every child process

settle_heap()


def pytest_collection_finish():
    """Freeze what collecting imported too (the test modules, matplotlib, scipy): no
    collection need walk it again."""
    settle_heap()


@pytest.fixture(scope="module")
def no_stored_results():
    """The step-size check's results kept on disk (usvjax.backend.memo) off, for tests
    that count compilations: with them a check may or may not compile its Jacobian, as
    another test (or worker, or run) has stored its inputs or not, and a count would
    depend on that history."""
    from usvjax.backend import memo

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(memo, "results_folder", lambda: None)
        yield
