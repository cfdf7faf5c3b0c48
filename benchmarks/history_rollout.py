"""A single rollout with its history (as ``usvjax reproduce`` and ``usvjax run`` take it),
this checkout against another: first call (compile and run) and best-of-5 run, each case
in a fresh process, float64, dt = 1e-3, the trajectory's horizon, the cache off.

    python benchmarks/history_rollout.py --baseline DIR [--cases C4:SET1,C2:SET2] [--rounds 2]

DIR: a checkout of another commit (``git worktree add DIR COMMIT``), run alternately with
this one (``PYTHONPATH=DIR``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import usvjax
ctrl, traj = sys.argv[1], sys.argv[2]
run = lambda: usvjax.simulate(ctrl, traj, history=True, check_dt=False)
t0 = time.perf_counter(); jax.block_until_ready(run()); first = time.perf_counter() - t0
best = 1e9
for _ in range(5):
    t0 = time.perf_counter()
    jax.block_until_ready(run())
    best = min(best, time.perf_counter() - t0)
print(json.dumps({"first_s": first, "run_s": best}))
"""


def _row(checkout: Path, ctrl: str, traj: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(checkout), "USVJAX_CACHE_DIR": ""}
    # in the checkout: ``python -c`` puts the working folder before PYTHONPATH
    proc = subprocess.run([sys.executable, "-c", _CHILD, ctrl, traj], env=env, cwd=checkout,
                          capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        raise SystemExit(f"error: {checkout}: {proc.stderr.strip().splitlines()[-1:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True)
    ap.add_argument("--cases", default="C4:SET1,C2:SET2")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    base = Path(args.baseline).resolve()
    if not (base / "usvjax" / "__init__.py").exists():
        print(f"error: --baseline {base} is not a usvjax checkout", file=sys.stderr)
        return 2
    print("| round | case | checkout | first call [s] | run [s] |\n|---|---|---|---|---|")
    for r in range(args.rounds):
        for case in args.cases.split(","):
            ctrl, traj = case.split(":")
            for label, checkout in (("baseline", base), ("this", ROOT)):
                row = _row(checkout, ctrl, traj)
                print(f"| {r + 1} | {ctrl} {traj} | {label} | {row['first_s']:.2f} | "
                      f"{row['run_s']:.3f} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
