"""The gain edit, A/B: a warm ``usvjax run`` of ``first_answer.py``'s mission after a
new C4 ``Kv``, this checkout and another in turn.

    python benchmarks/ab_edit.py --baseline DIR [-n 8] [--figures]

Each run is a fresh process (``python -m usvjax run FILE --no-figures`` in the checkout's
folder) on the mission with a ``Kv`` no run before it used, so that, as after a user's
edit, the step-size check's eigenvalues are new (its Jacobian's program read from the
cache and run) and the rollouts' programs come from the cache. The two checkouts share
the user's compilation cache (``usvjax cache info``); the first pair is not counted.
Prints each side's seconds and the ratio pair by pair (minimum, median, maximum), timed
as ``ab_command.py`` times a command.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import tempfile
from pathlib import Path

from ab_command import _row, timed_run
from first_answer import _mission

ROOT = Path(__file__).resolve().parent.parent


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--baseline", required=True, help="a checkout of another commit")
    ap.add_argument("-n", type=int, default=8, help="counted runs of each (default 8)")
    ap.add_argument("--figures", action="store_true", help="run with the figures")
    args = ap.parse_args(argv)
    sides = {"this": ROOT, "base": Path(args.baseline).resolve()}
    text = _mission(ROOT)
    if "Kv = 100.0" not in text:
        ap.error("the mission has no 'Kv = 100.0' to edit")
    times: dict[str, list[float]] = {k: [] for k in sides}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.n + 1):
            order = list(sides) if i % 2 == 0 else list(sides)[::-1]
            for j, side in enumerate(order):
                path = Path(tmp) / f"mission_{side}.toml"
                kv = 100.0 + 0.25 * (2 * i + j + 1)  # a value no run before used
                path.write_text(text.replace("Kv = 100.0", f"Kv = {kv}"))
                figures = [] if args.figures else ["--no-figures"]
                argv_run = [sys.executable, "-m", "usvjax", "run", str(path),
                            "--out", str(Path(tmp) / f"out_{side}"), *figures]  # fmt: skip
                line = f"cd {shlex.quote(str(sides[side]))} && {shlex.join(argv_run)}"
                wall, _, _ = timed_run(line)
                if i > 0:
                    times[side].append(wall)
    print(f"{'':<12} {'min':>9} {'median':>9} {'max':>9}")
    for side, v in times.items():
        print(_row(f"{side} wall s", v))
    ratios = [a / b for a, b in zip(times["this"], times["base"], strict=True)]
    print(_row("this/base", ratios, ".4f"))
    return times


if __name__ == "__main__":
    main()
