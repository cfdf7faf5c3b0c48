"""Two whole commands timed in turn, A B A B ..., as a user starts them.

    python benchmarks/ab_command.py [-n 8] [--warmup 1] --a "CMD_A" --b "CMD_B"

Each command is one shell line (``bash -c``), started ``-n`` times after ``--warmup``
uncounted runs of each. A run's wall seconds are read just before the process starts
and just after it is reaped; its CPU seconds (user + system) and peak memory are the
operating system's accounting of the finished child (``os.wait4``). The figures are
the median, minimum and maximum over the runs, and the ratio A/B is taken pair by pair
(run i of A against run i of B), so a host whose speed drifts during the call moves
both sides of a pair together. Quote the medians. The output of the commands is
thrown away; a command that fails stops the benchmark with its exit status.

``docs/performance.md`` cites whole-command figures taken this way (for example a warm
``usvjax run`` in a checkout against the same command in a ``git worktree`` of the
commit before: ``--b "cd /tmp/base && python -m usvjax run ..."``).
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time


def timed_run(command: str) -> tuple[float, float, float]:
    """(wall s, cpu s, peak MiB) of ``bash -c command``, its output discarded.

    Raises:
        SystemExit: the command exited non-zero.
    """
    t0 = time.perf_counter()
    proc = subprocess.Popen(["bash", "-c", command], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    # os.wait4 reaped the child: Popen is told its status, or it would wait for it again
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode != 0:
        raise SystemExit(f"error: exit {proc.returncode}: {command}")
    # ru_maxrss is in KiB on Linux: the largest process the command waited for
    return wall, usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024


def _row(label: str, values: list[float], fmt: str = ".3f") -> str:
    return (f"{label:<12} {min(values):>9{fmt}} {statistics.median(values):>9{fmt}} "
            f"{max(values):>9{fmt}}")  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--a", required=True, help="command A (one shell line)")
    p.add_argument("--b", required=True, help="command B, the baseline")
    p.add_argument("-n", type=int, default=8, help="counted runs of each (default 8)")
    p.add_argument("--warmup", type=int, default=1, help="uncounted runs of each first")
    args = p.parse_args(argv)
    if args.n < 1 or args.warmup < 0:
        p.error("-n must be >= 1 and --warmup >= 0")
    for _ in range(args.warmup):
        timed_run(args.a)
        timed_run(args.b)
    runs = {"A": [], "B": []}
    for i in range(args.n):
        runs["A"].append(timed_run(args.a))
        runs["B"].append(timed_run(args.b))
        print(f"run {i + 1}/{args.n}: A {runs['A'][-1][0]:.3f} s, B {runs['B'][-1][0]:.3f} s",
              file=sys.stderr)  # fmt: skip
    print(f"A = {args.a}\nB = {args.b}\n{'':<12} {'min':>9} {'median':>9} {'max':>9}")
    for side in ("A", "B"):
        wall, cpu, peak = zip(*runs[side], strict=True)
        print(_row(f"{side} wall s", list(wall)))
        print(_row(f"{side} cpu s", list(cpu)))
        print(_row(f"{side} peak MiB", list(peak), ".1f"))
    ratio = [a[0] / b[0] for a, b in zip(runs["A"], runs["B"], strict=True)]
    print(_row("A/B wall", ratio, ".4f"))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
