"""Where the test suite's time goes: JAX tracing, lowering and XLA compilation per test.

    rm -rf /tmp/c /tmp/p
    USVJAX_TEST_JAX_CACHE=/tmp/c USVJAX_SUITE_PROFILE=/tmp/p PYTHONPATH=benchmarks \
        python -m pytest -p suite_profile [-m slow --dist loadgroup]
    python benchmarks/suite_profile.py /tmp/p [--top 25]

As a pytest plugin (``-p suite_profile``) it records, in each xdist worker, the seconds
``jax.monitoring`` reports for tracing, lowering to MLIR and XLA compilation (of which
reading programs back from the persistent cache), the cache's hits and misses, and the
test's own wall time, per test, into one JSON file per worker under
``USVJAX_SUITE_PROFILE``. Processes the tests start (the CLI, notebooks' kernels) are
not counted. As a script it sums the files: the totals, the time in compilations under
0.1 s (eager operations), and the tests that compile the most.
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import sys
from pathlib import Path

_EVENTS = {
    "/jax/core/compile/jaxpr_trace_duration": "trace_s",
    "/jax/core/compile/jaxpr_to_mlir_module_duration": "lower_s",
    "/jax/core/compile/backend_compile_duration": "compile_s",
    # inside compile_s: reading a program back from the persistent cache
    "/jax/compilation_cache/cache_retrieval_time_sec": "read_s",
}
_COUNTS = {
    "/jax/compilation_cache/cache_hits": "cache_hits",
    "/jax/compilation_cache/cache_misses": "cache_misses",
}
_current = {"test": "<collection>"}
_per_test: dict = collections.defaultdict(lambda: collections.defaultdict(float))


def _listener(event, duration, **_):
    name = _EVENTS.get(event)
    if name is not None:
        row = _per_test[_current["test"]]
        row[name] += duration
        if name == "compile_s" and duration < 0.1:
            row["small_compile_s"] += duration
            row["small_compiles"] += 1


def _count(event, **_):
    name = _COUNTS.get(event)
    if name is not None:
        _per_test[_current["test"]][name] += 1


def pytest_configure(config):
    if os.environ.get("USVJAX_SUITE_PROFILE"):
        import jax.monitoring

        jax.monitoring.register_event_duration_secs_listener(_listener)
        jax.monitoring.register_event_listener(_count)


def pytest_runtest_setup(item):
    _current["test"] = item.nodeid


def pytest_runtest_logreport(report):
    # xdist's controller sees each worker's reports again (with .node): count them once
    if report.when in ("setup", "call") and getattr(report, "node", None) is None:
        _per_test[report.nodeid]["wall_s"] += report.duration


def pytest_sessionfinish():
    folder = os.environ.get("USVJAX_SUITE_PROFILE")
    if folder:
        Path(folder).mkdir(parents=True, exist_ok=True)
        worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
        data = {k: dict(v) for k, v in _per_test.items()}
        if not data:  # xdist's controller runs no test
            return
        (Path(folder) / f"{worker}.json").write_text(json.dumps(data))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", help="the USVJAX_SUITE_PROFILE folder of a finished run")
    ap.add_argument("--top", type=int, default=25, help="tests listed, by compile time")
    args = ap.parse_args(argv)
    files = sorted(Path(args.folder).glob("*.json"))
    if not files or args.top < 0:
        print(f"error: no profile files in {args.folder!r} (or --top {args.top} < 0)",
              file=sys.stderr)  # fmt: skip
        return 2
    tests: dict = collections.defaultdict(lambda: collections.defaultdict(float))
    for f in files:
        for test, row in json.loads(f.read_text()).items():
            for k, v in row.items():
                tests[test][k] += v
    total = collections.Counter()
    for row in tests.values():
        total.update(row)
    print(f"{len(files)} worker file(s), {len(tests)} tests; seconds summed over workers:")
    for k in ("wall_s", "compile_s", "read_s", "trace_s", "lower_s", "small_compile_s"):
        print(f"  {k:16s} {total[k]:8.1f}")
    print(f"  small_compiles   {int(total['small_compiles']):8d}  (each under 0.1 s)")
    for k in ("cache_hits", "cache_misses"):
        print(f"  {k:16s} {int(total[k]):8d}")
    print("| compile s | trace s | wall s | test |")
    print("|---|---|---|---|")
    for test, row in sorted(tests.items(), key=lambda kv: -kv[1]["compile_s"])[: args.top]:
        print(f"| {row['compile_s']:.1f} | {row['trace_s']:.1f} | {row['wall_s']:.1f} | {test} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
