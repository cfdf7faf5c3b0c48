"""What a fresh process pays before usvjax's first line: seconds to import NumPy,
ml_dtypes, JAX and usvjax's CLI, each in a fresh interpreter, with the versions found.

    python benchmarks/import_time.py [--vs PYTHON] [--rounds 5]

``--vs PYTHON``: another interpreter (another virtual environment's ``bin/python``, for
example one with a different ml_dtypes), run in the same rounds, alternating with this
one. Each row is the median over the rounds, then the smallest and largest.
"""

from __future__ import annotations

import argparse
import statistics
import sys

from _fresh import fresh_row

#: Each import is timed on its own, after the ones before it in the list (so "jax" is the
#: seconds jax adds to NumPy and ml_dtypes already imported).
_MODULES = ("numpy", "ml_dtypes", "jax", "usvjax.cli")

_CHILD = """
import json, sys, time
from importlib import import_module, metadata
out = {}
for name in sys.argv[1:]:
    t0 = time.perf_counter()
    import_module(name)
    out[name] = time.perf_counter() - t0
out["versions"] = {d: metadata.version(d) for d in ("numpy", "ml_dtypes", "jax", "jaxlib")}
print(json.dumps(out))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--vs", metavar="PYTHON", help="another interpreter, alternating")
    ap.add_argument("--rounds", type=int, default=5)
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    pythons = [sys.executable] + ([args.vs] if args.vs else [])
    rows = {p: [] for p in pythons}
    for _ in range(args.rounds):
        for p in pythons:
            row = fresh_row(_CHILD, *_MODULES, label=p, python=p)
            if row is None:
                return 2
            rows[p].append(row)
    for p in pythons:
        versions = rows[p][0]["versions"]
        print(f"{p}: " + ", ".join(f"{k} {v}" for k, v in versions.items()))
        total = [sum(r[m] for m in _MODULES) for r in rows[p]]
        for name, secs in [(m, [r[m] for r in rows[p]]) for m in _MODULES] + [("all", total)]:
            print(
                f"  {name:<12} {statistics.median(secs):6.3f} s"
                f"  ({min(secs):.3f} to {max(secs):.3f}, {args.rounds} fresh processes)"
            )
    return 0


if __name__ == "__main__":
    sys.exit(main())
