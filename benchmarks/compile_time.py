"""Seconds to trace and compile one short rollout, and its gradient, per controller and SET.

    python benchmarks/compile_time.py [--controllers C2,C4] [--trajectories SET1,SET2]
                                      [--checkpoint] [--json]

What bounds the test suite's time: each distinct program compiles once, and a test of a
model family builds its own. Every configuration is timed in a fresh process (nothing
cached, no persistent cache), float64, continuous mode, dt = 2e-3 to t = 0.2 s (the
horizon changes the compile time little: the scan body is the program). "trace" is
``jax.jit(f).lower`` (tracing, differentiation and lowering), "compile" is XLA's
``.compile()``; the gradient is of the summed MIAC with respect to the gains.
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
import usvjax
ctrl, traj, checkpoint = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
gains = {"C1": usvjax.linear_gains, "C2": usvjax.pid_gains}.get(ctrl, usvjax.smc_gains)()
rollout = usvjax.make_rollout(ctrl, traj, dt=2e-3, t_final=0.2, checkpoint=checkpoint)
v = usvjax.cybership2()
rest = (v, v, usvjax.disturbance(), *usvjax.initial_state(traj))
row = {"controller": ctrl, "trajectory": traj}
for name, fn, args in (("rollout", rollout, (gains, *rest)),
                       ("gradient", jax.grad(lambda g: rollout(g, *rest).miac.sum()), (gains,))):
    t0 = time.perf_counter()
    lowered = jax.jit(fn).lower(*args)
    t1 = time.perf_counter()
    lowered.compile()
    row[name] = {"trace_s": t1 - t0, "compile_s": time.perf_counter() - t1}
print(json.dumps(row))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="C2,C4")
    ap.add_argument("--trajectories", default="SET1,SET2")
    ap.add_argument("--checkpoint", action="store_true",
                    help="make_rollout(checkpoint=True): jax.checkpoint each step")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    rows = []
    for ctrl in args.controllers.split(","):
        for traj in args.trajectories.split(","):
            row = fresh_row(
                _CHILD, ctrl, traj, str(int(args.checkpoint)), label=f"{ctrl} on {traj}"
            )
            if row is None:
                return 2
            rows.append(row)
            if not args.json:
                r = rows[-1]
                print(f"{ctrl} {traj}: rollout trace {r['rollout']['trace_s']:.2f} s, compile "
                      f"{r['rollout']['compile_s']:.2f} s; gradient trace "
                      f"{r['gradient']['trace_s']:.2f} s, compile "
                      f"{r['gradient']['compile_s']:.2f} s", flush=True)  # fmt: skip
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
