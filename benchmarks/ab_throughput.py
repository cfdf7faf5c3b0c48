"""Side-by-side throughput of two checkouts, alternating in one run (the machine drifts).

    python benchmarks/ab_throughput.py --base /path/to/other/checkout [--rounds 2]

Each round times ``usvjax.cli.bench.throughput`` (C2 and C4 on SET1, 2 s, batch 1024, as
many forced host devices as cores) in a fresh process per checkout and precision,
alternating base and this checkout; the best of the rounds is printed per row. The base
checkout runs with ``PYTHONPATH`` pointing at it, so the interpreter must not have this
checkout installed in editable mode (use a second virtual environment for ``--python``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

_CODE = (
    "import json\n"
    "try:\n    from usvjax.cli.bench import throughput\n"
    "except ImportError:  # a checkout from before usvjax/cli/\n"
    "    from usvjax.benchmark import throughput\n"
    "print(json.dumps(throughput({x64}, {devices}, ['C2', 'C4'], [1024], 1e-3, 2.0, 3)))"
)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="the other checkout's root")
    ap.add_argument("--python", default=sys.executable, help="interpreter for the base")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    here = Path(__file__).resolve().parent.parent
    devices = os.cpu_count() or 1
    trees = {"base": (args.python, args.base), "this": (sys.executable, str(here))}
    best: dict = {}
    for rnd in range(args.rounds):
        for x64 in (True, False):
            for name, (py, root) in trees.items():
                env = dict(os.environ, PYTHONPATH=root)
                code = _CODE.format(x64=x64, devices=devices)
                proc = subprocess.run(
                    [py, "-c", code], cwd="/", env=env, capture_output=True, text=True
                )
                if proc.returncode:
                    print(proc.stderr[-2000:], file=sys.stderr)
                    return 1
                for r in json.loads(proc.stdout.strip().splitlines()[-1]):
                    key = (name, r["controller"], r["dtype"])
                    best[key] = max(best.get(key, 0.0), r["rollout_steps_per_s"])
                    print(f"round {rnd}: {key} {r['rollout_steps_per_s']:.3g}", file=sys.stderr)
    print("| controller | dtype | base steps/s | this steps/s |")
    print("|---|---|---|---|")
    for c in ("C2", "C4"):
        for d in ("float64", "float32"):
            print(f"| {c} | {d} | {best[('base', c, d)]:.3g} | {best[('this', c, d)]:.3g} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
