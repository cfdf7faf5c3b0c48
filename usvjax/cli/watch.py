"""``usvjax run FILE --watch``: run a scenario file again each time it changes, in one
process.

A fresh ``usvjax run`` pays, before its first number, for importing JAX, parsing, and
tracing and lowering every program, even when each is read back from the compilation
cache (docs/performance.md, "The edit loop in one process"). A process that stays pays
that once: an edited value runs on the programs it already holds, since the programs
depend on structure only. An edit that changes the structure (another controller, the
step count) compiles as a first run would.
"""

from __future__ import annotations

import sys
import time
import tomllib
from collections.abc import Callable
from pathlib import Path

__all__ = ["watched_files", "watch", "watch_scenario"]


def watched_files(path: str | Path) -> tuple[Path, ...]:
    """The scenario file and the files it names that its run reads: a ``[vessel]`` or
    ``[model]`` ``file`` and a ``[replay]`` ``log`` (relative to the scenario's folder).

    An unreadable or invalid file names itself only; its run reports why.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return (path,)
    tables = [data.get(t) for t in ("vessel", "model", "replay")]
    named = [t.get(k) for t, k in zip(tables, ("file", "file", "log"), strict=True)
             if isinstance(t, dict)]  # fmt: skip
    return (path, *(path.parent / n for n in named if isinstance(n, str)))


def _contents(paths: tuple[Path, ...]) -> tuple[bytes | None, ...]:
    out = []
    for p in paths:
        try:
            out.append(p.read_bytes())
        except OSError:  # an editor may remove the file for a moment while it saves
            out.append(None)
    return tuple(out)


def watch(
    files: Callable[[], tuple[Path, ...]],
    action: Callable[[], None],
    *,
    interval: float = 0.2,
    runs: int | None = None,
    sleep: Callable[[float], None] = time.sleep,
) -> int:
    """Call ``action()`` now, then each time the contents of ``files()`` change and stay
    unchanged for one more look (an editor that writes a file in two steps runs once).

    Args:
        files: the paths to watch, asked again at each look (an edit may name others).
        action: one run. Its ``ValueError`` (a bad edit) is printed as one line and the
            watch goes on; anything else propagates.
        interval: seconds between looks.
        runs: stop after this many calls of ``action`` (None: until interrupted).
        sleep: how to wait ``interval`` (tests pass their own).

    Returns:
        The number of calls of ``action``.
    """
    seen = _contents(files())
    action()
    done = 1
    while runs is None or done < runs:
        sleep(interval)
        now = _contents(files())
        if now == seen:
            continue
        sleep(interval)
        if _contents(files()) != now:  # still being written: look again
            continue
        seen = now
        try:
            action()
        except ValueError as err:
            print(f"usvjax run: error: {err}", file=sys.stderr)
        done += 1
    return done


def watch_scenario(
    path: str | Path,
    out: str | Path,
    *,
    figures: bool = True,
    allow_import: bool = False,
    **kw,
) -> int:
    """``usvjax run PATH --watch``: run the scenario, then again after each change.

    The first run's bad file is an error like ``usvjax run``'s (``ValueError``); a later
    one is printed and the watch goes on, its results left as they were. So is an edit
    of ``[simulation] dtype``: JAX's float64 flag is set once, before the first run.
    Ctrl-C stops.

    Args:
        path: the scenario file.
        out: the output folder, written again by each run.
        figures: write the figures too.
        allow_import: ``--allow-import``. A module it imports is not read again.
        **kw: passed to :func:`watch` (``interval``, ``runs``, ``sleep``).

    Returns:
        0.
    """
    from usvjax.clock import since_process_start
    from usvjax.config.scenario import load_scenario
    from usvjax.experiments.scenario_run import run_scenario
    from usvjax.validation import dtype_name

    dtype = dtype_name()
    first = True

    def once():
        nonlocal first
        t0 = time.perf_counter()
        scenario = load_scenario(path, allow_import=allow_import)
        if scenario.dtype != dtype:
            raise ValueError(f"[simulation] dtype is {scenario.dtype!r} now and this process "
                             f"runs {dtype!r}: start usvjax run again to change it")  # fmt: skip
        run_scenario(scenario, out, figures=figures)
        took = (f"{since_process_start():.1f} s since start" if first
                else f"{time.perf_counter() - t0:.1f} s for this edit")  # fmt: skip
        first = False
        print(
            f"results in {out}/ ({took}); watching {path} for changes (Ctrl-C stops)",
            file=sys.stderr,
        )

    try:
        watch(lambda: watched_files(path), once, **kw)
    except KeyboardInterrupt:
        print("stopped", file=sys.stderr)
    return 0
