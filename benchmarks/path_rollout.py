"""One path-following rollout of ``scenarios/otter_at_sea.toml`` (ILOS, 120 s at dt =
0.02 s), this checkout against another: first call (compile and run) and best-of-5 run,
sampled with its delay and every element, and continuous without elements; each case in
a fresh process, float64, the cache off. Metrics only, or with ``--history`` the history
too (what ``usvjax run`` takes).

    python benchmarks/path_rollout.py --baseline DIR [--rounds 2] [--history]

DIR: a checkout of another commit (``git worktree add DIR COMMIT``), run alternately with
this one (``PYTHONPATH=DIR``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from _fresh import fresh_row

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
from usvjax.experiments.path_run import path_grid
from usvjax.config.scenario import load_scenario
from usvjax.guidance.path_following import follow_path, path_of
sc = load_scenario(sys.argv[1])
traj = sc.source["trajectory"]
path = path_of(traj["points"], closed=traj.get("closed", False))
n, mode = path_grid(sc, path)
bare, history = sys.argv[2] == "bare", sys.argv[3] == "1"
dist, mode = (None, None) if bare else (sc.dist, mode)
run = lambda: follow_path(sc.plant, path, sc.guidance[-1], dt=sc.dt, n_steps=n,
                          current=sc.current, ds_scale=sc.dist.ds_scale, eta0=sc.eta0,
                          model=sc.model, dist=dist, mode=mode, history=history)
t0 = time.perf_counter(); jax.block_until_ready(run()); first = time.perf_counter() - t0
best = 1e9
for _ in range(5):
    t0 = time.perf_counter()
    jax.block_until_ready(run())
    best = min(best, time.perf_counter() - t0)
print(json.dumps({"first_s": first, "run_s": best, "steps": n}))
"""


def _row(checkout: Path, case: str, history: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": str(checkout), "USVJAX_CACHE_DIR": ""}
    scenario = str(ROOT / "scenarios" / "otter_at_sea.toml")
    row = fresh_row(_CHILD, scenario, case, str(int(history)), label=f"{checkout} {case}",
                    env=env, cwd=checkout)  # fmt: skip
    if row is None:
        raise SystemExit(2)
    return row


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", required=True)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--history", action="store_true", help="with the history")
    args = ap.parse_args(argv)
    base = Path(args.baseline).resolve()
    if not (base / "usvjax" / "__init__.py").exists():
        print(f"error: --baseline {base} is not a usvjax checkout", file=sys.stderr)
        return 2
    print("| round | case | checkout | first call [s] | run [s] |\n|---|---|---|---|---|")
    for r in range(args.rounds):
        for case, label in (("at_sea", "sampled, every element"), ("bare", "continuous, none")):
            for name, checkout in (("baseline", base), ("this", ROOT)):
                row = _row(checkout, case, args.history)
                print(f"| {r + 1} | {label} | {name} | {row['first_s']:.2f} | "
                      f"{row['run_s']:.3f} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
