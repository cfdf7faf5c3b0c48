"""The memory a ``usvjax run --watch`` process holds over repeated edits, this checkout
against another.

    python benchmarks/watch_memory.py --baseline DIR [--edits 4] [--rounds 2] [--empty-cache]

Each round starts one watch process per checkout, in turn, on ``first_answer.py``'s
mission (``PYTHONPATH`` at the checkout, no figures), and saves a new C4 ``Kv`` ``--edits``
times; the figure is the process's resident memory (``VmRSS``, Linux) after its first run
and after each edit's run, read when its "results in" line appears. The user's cache
is used (warm after one round), or with ``--empty-cache`` a new one per process, so that
every program compiles.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from first_answer import _mission, _next_result


def _rss_mib(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS"):
            return int(line.split()[1]) // 1024
    raise RuntimeError("no VmRSS")


def watch_rss(checkout: Path, work: Path, edits: int, cache: Path | None) -> list[int]:
    """RSS [MiB] after the first run and after each edit's run."""
    work.mkdir(parents=True)
    scenario = work / "mission.toml"
    text = _mission(checkout)
    scenario.write_text(text)
    env = dict(os.environ, PYTHONPATH=str(checkout))
    if cache is not None:
        env["USVJAX_CACHE_DIR"] = str(cache)
    argv = [sys.executable, "-m", "usvjax", "run", str(scenario), "--watch", "--no-figures",
            "--out", str(work / "out")]  # fmt: skip
    proc = subprocess.Popen(argv, cwd=checkout, env=env, text=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)  # fmt: skip
    try:
        _next_result(proc)
        rss = [_rss_mib(proc.pid)]
        for i in range(edits):
            scenario.write_text(text.replace("Kv = 100.0", f"Kv = {101.0 + i}"))
            _next_result(proc)
            rss.append(_rss_mib(proc.pid))
    finally:
        proc.terminate()
        proc.wait(timeout=60)
    return rss


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", required=True, type=Path, help="a checkout of another commit")
    p.add_argument("--edits", type=int, default=4)
    p.add_argument("--rounds", type=int, default=2)
    p.add_argument("--empty-cache", action="store_true")
    args = p.parse_args(argv)
    this = Path(__file__).resolve().parent.parent
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds):
            for label, checkout in (("this", this), ("baseline", args.baseline.resolve())):
                work = Path(tmp) / f"{label}-{r}"
                cache = work / "cache" if args.empty_cache else None
                rss = watch_rss(checkout, work, args.edits, cache)
                print(f"round {r + 1} {label}: RSS MiB after each run {rss}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
