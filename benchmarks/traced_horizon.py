"""A metrics-only rollout with its horizon as structure (one program per t_final) or as
a value (``usvjax.simulate(..., history=False, traced_horizon=True)``: one program for
every t_final): first call (compile and run) and best-of-5 run, each case in a fresh
process, float64, dt = 1e-3, the trajectory's horizon, the persistent cache off. (A
history run takes its horizon as a value always: ``benchmarks/history_rollout.py``.)

    python benchmarks/traced_horizon.py [--cases C4:SET1,C2:SET2] [--rounds 2]
"""

from __future__ import annotations

import argparse
import sys

from _fresh import fresh_row

_CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import usvjax
ctrl, traj, traced = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
run = lambda: usvjax.simulate(ctrl, traj, history=False, check_dt=False,
                              traced_horizon=traced)
t0 = time.perf_counter(); jax.block_until_ready(run()); first = time.perf_counter() - t0
best = 1e9
for _ in range(5):
    t0 = time.perf_counter()
    jax.block_until_ready(run())
    best = min(best, time.perf_counter() - t0)
print(json.dumps({"first_s": first, "run_s": best}))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="C4:SET1,C2:SET2")
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    print("| round | case | horizon | first call [s] | run [s] |\n|---|---|---|---|---|")
    for r in range(args.rounds):
        for case in args.cases.split(","):
            ctrl, traj = case.split(":")
            for traced in ("0", "1"):
                row = fresh_row(_CHILD, ctrl, traj, traced, label=case)
                if row is None:
                    return 1
                kind = "value" if traced == "1" else "structure"
                print(f"| {r + 1} | {ctrl} {traj} | {kind} | {row['first_s']:.2f} | "
                      f"{row['run_s']:.3f} |", flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
