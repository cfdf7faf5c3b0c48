"""Seconds to trace and compile one short rollout, and its gradient, per controller and SET.

    python benchmarks/compile_time.py [--controllers C2,C4] [--trajectories SET1,SET2]
                                      [--checkpoint] [--no-boundaries] [--ts TS] [--no-compile]
                                      [--baseline DIR] [--rounds 1] [--json]

What bounds the test suite's time: each distinct program compiles once, and a test of a
model family builds its own. Every configuration is timed in a fresh process (nothing
cached, no persistent cache), float64, continuous mode, dt = 2e-3 to t = 0.2 s (the
horizon changes the compile time little: the scan body is the program). "trace" is
``jax.jit(f).trace`` (tracing and, for the gradient, differentiation), "lower" its
lowering to MLIR, "compile" XLA's ``.compile()``; the gradient is of the summed MIAC
with respect to the gains. The rollout has fusion boundaries, as the tuning loss and
sweeps build it (``make_rollout``'s default); ``--no-boundaries`` builds it without, as
``usvjax.simulate`` does; ``--ts TS`` runs it in sampled mode (a zero-order hold of TS
seconds, as the tuning loss does). ``--no-compile`` skips XLA (the tracing figures only).

``--baseline DIR``: a checkout of another commit (``git worktree add DIR COMMIT``), run in
the same rounds, alternating with this one (``PYTHONPATH=DIR``). With compilation each
row prints the gradient's bits' digest, the same where two checkouts compute the same.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from _fresh import fresh_row

ROOT = Path(__file__).resolve().parent.parent

_CHILD = r"""
import hashlib, json, sys, time
import numpy as np
import jax
jax.config.update("jax_enable_x64", True)
import usvjax
ctrl, traj = sys.argv[1], sys.argv[2]
checkpoint, boundaries, compile_too = (a == "1" for a in sys.argv[3:6])
mode = {"mode": "sampled", "ts": float(sys.argv[6])} if sys.argv[6] != "-" else {}
gains = {"C1": usvjax.linear_gains, "C2": usvjax.pid_gains}.get(ctrl, usvjax.smc_gains)()
rollout = usvjax.make_rollout(ctrl, traj, dt=2e-3, t_final=0.2, checkpoint=checkpoint,
                              fusion_boundaries=boundaries, **mode)
v = usvjax.cybership2()
rest = (v, v, usvjax.disturbance(), *usvjax.initial_state(traj))
row = {"controller": ctrl, "trajectory": traj}
for name, fn, args in (("rollout", rollout, (gains, *rest)),
                       ("gradient", jax.grad(lambda g: rollout(g, *rest).miac.sum()), (gains,))):
    t0 = time.perf_counter()
    traced = jax.jit(fn).trace(*args)
    t1 = time.perf_counter()
    lowered = traced.lower()
    t2 = time.perf_counter()
    row[name] = {"trace_s": t1 - t0, "lower_s": t2 - t1}
    if compile_too:
        compiled = lowered.compile()
        row[name]["compile_s"] = time.perf_counter() - t2
        if name == "gradient":
            leaves = jax.tree_util.tree_leaves(compiled(*args))
            bits = b"".join(np.asarray(x).tobytes() for x in leaves)
            row[name]["digest"] = hashlib.sha256(bits).hexdigest()[:12]
print(json.dumps(row))
"""


def _line(label: str, r: dict) -> str:
    parts = []
    for name in ("rollout", "gradient"):
        p = r[name]
        text = f"{name} trace {p['trace_s']:.2f} s, lower {p['lower_s']:.2f} s"
        if "compile_s" in p:
            text += f", compile {p['compile_s']:.2f} s"
        if "digest" in p:
            text += f" (gradient {p['digest']})"
        parts.append(text)
    return f"{label}{r['controller']} {r['trajectory']}: " + "; ".join(parts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--controllers", default="C2,C4")
    ap.add_argument("--trajectories", default="SET1,SET2")
    ap.add_argument("--checkpoint", action="store_true",
                    help="make_rollout(checkpoint=True): jax.checkpoint each step")  # fmt: skip
    ap.add_argument("--no-boundaries", action="store_true",
                    help="make_rollout(fusion_boundaries=False), as usvjax.simulate")  # fmt: skip
    ap.add_argument("--ts", type=float, help="sampled mode with this sample period [s]")
    ap.add_argument("--no-compile", action="store_true", help="trace and lower only")
    ap.add_argument("--baseline", metavar="DIR", type=Path,
                    help="another checkout, alternating with this one")  # fmt: skip
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    if args.rounds < 1:
        ap.error("--rounds must be at least 1")
    if args.baseline is not None and not (args.baseline / "usvjax").is_dir():
        ap.error(f"--baseline {args.baseline}: no usvjax/ package there")
    checkouts = [("", ROOT)] + ([("baseline ", args.baseline.resolve())] if args.baseline else [])
    flags = [str(int(f)) for f in (args.checkpoint, not args.no_boundaries, not args.no_compile)]
    flags.append("-" if args.ts is None else repr(args.ts))
    rows = []
    for _ in range(args.rounds):
        for ctrl in args.controllers.split(","):
            for traj in args.trajectories.split(","):
                for label, checkout in checkouts:
                    env = {**os.environ, "PYTHONPATH": str(checkout)}
                    row = fresh_row(_CHILD, ctrl, traj, *flags, label=f"{ctrl} on {traj}",
                                    env=env, cwd=checkout)  # fmt: skip
                    if row is None:
                        return 2
                    row["checkout"] = str(checkout)
                    rows.append(row)
                    if not args.json:
                        print(_line(label, row), flush=True)
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
