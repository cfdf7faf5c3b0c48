"""The first answer: ``usvjax reproduce`` and ``usvjax run`` as a new user meets them,
each a fresh process, with an empty and with a warm compilation cache, and the edit loop
(change one value of a scenario file, run again: seconds and new compiled programs).

    python benchmarks/first_answer.py [--baseline DIR] [--rounds 1] [--skip-edits]

The reproduce rows run it without figures (``--no-figures``) from an empty and from the
warm cache, then with its figures (the default) from the warm cache.

The edit loop is measured twice: a fresh ``usvjax run`` per edit, and one ``usvjax run
--watch`` process that sees each edit saved (seconds from the save to its "results in"
line, the watch's polling included), without figures and, for a gain, with them.

``--baseline DIR``: a checkout of another commit (``git worktree add DIR COMMIT``), run
in the same rounds, alternating with this one (``PYTHONPATH=DIR python -m usvjax``).
A checkout without ``usvjax cache`` has no cache of its own: its "warm" row then points
JAX's own cache at the folder by environment variables, as a user could.

New programs are the entries the run added to the cache folder (every compilation is
written there: ``usvjax.backend.cache``), not counting the results kept beside them
(``usvjax.backend.memo``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent


def _entries(folder: Path) -> int:
    """Compiled programs in ``folder`` (not the results kept beside them,
    ``usvjax.backend.memo``)."""
    if not folder.exists():
        return 0
    return sum(1 for p in folder.rglob("*") if p.is_file() and "usvjax-results" not in p.parts)


def _has_cache_command(checkout: Path) -> bool:
    return (checkout / "usvjax" / "backend" / "cache.py").exists()


def _env(checkout: Path, cache: Path) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMPILATION")}
    env["PYTHONPATH"] = str(checkout)
    if _has_cache_command(checkout):
        env["USVJAX_CACHE_DIR"] = str(cache)
    else:
        env["JAX_COMPILATION_CACHE_DIR"] = str(cache)
        env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
        env["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"
    return env


def _run(checkout: Path, cache: Path, argv: list[str]) -> tuple[float, int]:
    """Wall seconds of ``python -m usvjax *argv`` from ``checkout``, and the new entries."""
    env = _env(checkout, cache)
    before = _entries(cache)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "usvjax", *argv], env=env, cwd=checkout,
                          capture_output=True, text=True)  # fmt: skip
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise SystemExit(f"error: {checkout}: usvjax {' '.join(argv)}: "
                         f"{proc.stderr.strip().splitlines()[-1:]}")  # fmt: skip
    return wall, _entries(cache) - before


#: The mission of the edit loop: scenarios/waypoints.toml over its first 20 s, with a
#: sea, C4's gains and an initial state, so that each edit below changes a value only.
_ADDED = """
[environment.waves]
hs = 0.05
tp = 1.2

[gains.C4]
Kv = 100.0

[initial]
eta = [0.0, 0.0, 0.0]
"""

#: One edit per row: (what, old text, new text).
EDITS = [
    ("a gain", "Kv = 100.0", "Kv = 90.0"),
    ("the sea", "hs = 0.05", "hs = 0.08"),
    ("a waypoint (same count)", "[30.0, 0.0]", "[31.0, 0.0]"),
    ("the initial state", "eta = [0.0, 0.0, 0.0]", "eta = [0.5, 0.0, 0.0]"),
    ("t_final", "t_final = 20.0", "t_final = 21.0"),
]


def _mission(checkout: Path) -> str:
    text = (checkout / "scenarios" / "waypoints.toml").read_text()
    return text.replace('mode = "continuous"', 'mode = "continuous"\nt_final = 20.0') + _ADDED


def _edit_rows(checkout: Path, work: Path, cache: Path) -> list[tuple[str, float, int]]:
    base = _mission(checkout)
    path = work / "mission.toml"
    path.write_text(base)
    argv = ["run", str(path), "--out", str(work / "out"), "--no-figures"]
    _run(checkout, cache, argv)  # the first run fills the cache
    rows = []
    for what, old, new in EDITS:
        path.write_text(base.replace(old, new, 1))
        wall, new_programs = _run(checkout, cache, argv)
        rows.append((what, wall, new_programs))
    return rows


def _has_watch(checkout: Path) -> bool:
    return (checkout / "usvjax" / "cli" / "watch.py").exists()


def _next_result(proc: subprocess.Popen) -> None:
    """Read the watch's stderr up to its next "results in" line."""
    for line in proc.stderr:
        if line.startswith("results in"):
            return
        if "error:" in line:
            raise SystemExit(f"error: usvjax run --watch: {line.strip()}")
    raise SystemExit(f"error: usvjax run --watch ended (rc {proc.wait()})")


def _watch_rows(checkout: Path, work: Path, cache: Path, figures: bool, edits) -> list:
    """(what, seconds from the save to its results, new programs) per edit, in one
    ``usvjax run --watch`` process."""
    base = _mission(checkout)
    path = work / "watched.toml"
    path.write_text(base)
    argv = [sys.executable, "-m", "usvjax", "run", str(path), "--watch",
            "--out", str(work / "watched"), *([] if figures else ["--no-figures"])]  # fmt: skip
    proc = subprocess.Popen(argv, env=_env(checkout, cache), cwd=checkout, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    rows = []
    try:
        _next_result(proc)
        for what, old, new in edits:
            before = _entries(cache)
            t0 = time.perf_counter()
            path.write_text(base.replace(old, new, 1))
            _next_result(proc)
            rows.append((what, time.perf_counter() - t0, _entries(cache) - before))
    finally:
        proc.terminate()  # SIGINT may be ignored: a background job's children inherit that
        proc.wait(timeout=60)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default=None, help="a checkout of another commit")
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--skip-edits", action="store_true")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        print("error: --rounds must be >= 1", file=sys.stderr)
        return 2
    checkouts = {"this": ROOT}
    if args.baseline is not None:
        base = Path(args.baseline).resolve()
        if not (base / "usvjax" / "__init__.py").exists():
            print(f"error: --baseline {base} is not a usvjax checkout", file=sys.stderr)
            return 2
        checkouts["baseline"] = base
    rep = ["reproduce", "--no-figures", "--json"]
    for r in range(args.rounds):
        for label, checkout in checkouts.items():
            work = Path(tempfile.mkdtemp(prefix="first-answer-"))
            cache = work / "cache"
            try:
                cold, n_cold = _run(checkout, cache, [*rep, "--out", str(work / "a")])
                warm, n_warm = _run(checkout, cache, [*rep, "--out", str(work / "b")])
                drawn, n_drawn = _run(checkout, cache, ["reproduce", "--json", "--out",
                                                        str(work / "c")])  # fmt: skip
                print(f"round {r + 1} {label}: reproduce empty cache {cold:.1f} s "
                      f"({n_cold} programs), warm {warm:.1f} s ({n_warm} new), warm with "
                      f"figures {drawn:.1f} s ({n_drawn} new)", flush=True)  # fmt: skip
                if not args.skip_edits:
                    for what, wall, n in _edit_rows(checkout, work, cache):
                        print(f"round {r + 1} {label}: run after editing {what}: {wall:.1f} s, "
                              f"{n} new programs", flush=True)  # fmt: skip
                if not args.skip_edits and _has_watch(checkout):
                    for figures, edits in ((False, EDITS), (True, EDITS[:1])):
                        for what, wall, n in _watch_rows(checkout, work, cache, figures, edits):
                            print(f"round {r + 1} {label}: run --watch"
                                  f"{'' if figures else ' --no-figures'}, editing {what}: "
                                  f"{wall:.1f} s, {n} new programs", flush=True)  # fmt: skip
            finally:
                shutil.rmtree(work, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
