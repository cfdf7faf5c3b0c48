"""Seconds to draw and write the figures of ``usvjax reproduce`` (Figs 4-11, eight PNGs),
this checkout against another, in fresh processes on the same histories.

    python benchmarks/figures.py [--baseline DIR] [--rounds 3] [--repeats 3]

Each child runs the eight rollouts of ``usvjax reproduce`` (compiled programs from the
user's cache), then times ``usvjax.experiments.plots.paper_figures`` ``--repeats`` times
into a temporary folder; the row is the best and the median of them. ``--baseline DIR``:
a checkout of another commit (``git worktree add DIR COMMIT``), run in the same rounds,
alternating with this one.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
from pathlib import Path

from _fresh import fresh_row

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, tempfile, time
from pathlib import Path
import jax
jax.config.update("jax_enable_x64", True)
import usvjax
from usvjax.experiments import plots, reproduce
usvjax.enable_compilation_cache()
folder = Path(tempfile.mkdtemp())
results = reproduce.run_all(reproduce.ReproduceConfig(out=folder).validate(), True)
seconds = []
for _ in range(int(sys.argv[1])):
    t0 = time.perf_counter()
    paths = plots.paper_figures(results, folder)
    seconds.append(time.perf_counter() - t0)
print(json.dumps({"seconds": seconds, "figures": len(paths)}))
"""


def _row(checkout: Path, repeats: int, label: str) -> dict | None:
    env = dict(os.environ, PYTHONPATH=str(checkout))
    return fresh_row(_CHILD, str(repeats), label=label, env=env, cwd=checkout)


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--baseline", type=Path, help="another checkout, run alternately")
    p.add_argument("--rounds", type=int, default=3)
    p.add_argument("--repeats", type=int, default=3, help="figure sets per process")
    args = p.parse_args(argv)
    checkouts = {"this": ROOT}
    if args.baseline is not None:
        checkouts["baseline"] = args.baseline.resolve()
    seconds = {name: [] for name in checkouts}
    for r in range(args.rounds):
        for name, checkout in checkouts.items():
            row = _row(checkout, args.repeats, name)
            if row is None:
                continue
            seconds[name] += row["seconds"]
            print(f"round {r + 1} {name}: {row['figures']} figures in "
                  + ", ".join(f"{s:.2f}" for s in row["seconds"]) + " s", flush=True)  # fmt: skip
    summary = {name: {"best_s": min(s), "median_s": statistics.median(s), "sets": len(s)}
               for name, s in seconds.items() if s}  # fmt: skip
    for name, row in summary.items():
        print(f"{name}: best {row['best_s']:.2f} s, median {row['median_s']:.2f} s "
              f"over {row['sets']} sets of figures")  # fmt: skip
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
