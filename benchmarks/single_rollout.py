"""A single rollout (no fusion boundaries, as ``usvjax.simulate`` runs it) with RK4's
stages looped or inlined: compile time and best-of-3 run time, forward and gradient.

    python benchmarks/single_rollout.py [--cases C2:SET1,C4:SET1,C4:SET2] [--t-final 5]

Each case and variant runs in a fresh process (nothing cached), float64, dt = 1e-3.
"forward" is the summed MIAC, "gradient" that of the summed smoothed MIAC with respect
to the gains. The inlined variant is forced by replacing
``ClosedLoop.loops_stages`` in the child (what ``usvjax.backend.loops_stages`` decides
for a batch with boundaries).
"""

from __future__ import annotations

import argparse
import json
import sys

from _fresh import fresh_row

_CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import usvjax, usvjax.simulation.closed_loop as cl
ctrl, traj, loop, t_final = sys.argv[1], sys.argv[2], sys.argv[3] == "1", float(sys.argv[4])
cl.ClosedLoop.loops_stages = property(lambda self: loop)
g = usvjax.get_controller(ctrl).default_gains()
r = usvjax.make_rollout(ctrl, traj, dt=1e-3, t_final=t_final, fusion_boundaries=False,
                        abs_smoothing=(1e-4,) * 3)
v, d = usvjax.cybership2(), usvjax.disturbance()
e0, ed0 = usvjax.initial_state(traj)
row = {"controller": ctrl, "trajectory": traj, "stages": "looped" if loop else "inlined"}
fns = (("forward", lambda g: r(g, v, v, d, e0, ed0).miac.sum()),
       ("gradient", jax.grad(lambda g: r(g, v, v, d, e0, ed0).smooth_miac.sum())))
for name, f in fns:
    t0 = time.perf_counter()
    c = jax.jit(f).lower(g).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(c(g))
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(c(g))
        best = min(best, time.perf_counter() - t)
    row[name] = {"compile_s": compile_s, "run_s": best}
print(json.dumps(row))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="C2:SET1,C4:SET1,C4:SET2")
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    rows = []
    for case in args.cases.split(","):
        ctrl, _, traj = case.partition(":")
        for loop in ("0", "1"):
            r = fresh_row(_CHILD, ctrl, traj, loop, str(args.t_final), label=case)
            if r is None:
                return 2
            rows.append(r)
            if not args.json:
                f, g = r["forward"], r["gradient"]
                print(f"{ctrl} {traj} {r['stages']}: forward compile {f['compile_s']:.2f} s, "
                      f"run {f['run_s']:.4f} s; gradient compile {g['compile_s']:.2f} s, "
                      f"run {g['run_s']:.4f} s", flush=True)  # fmt: skip
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
