"""A single rollout under two settings: compile time and best-of-3 run time, forward
and gradient.

    python benchmarks/single_rollout.py [--vary stages|small-loop|boundaries]
                                        [--cases C2:SET1,...] [--t-final 5] [--dt 1e-3]
                                        [--rounds 1] [--json]

``--vary stages`` (default): without fusion boundaries, RK4's stages looped or inlined,
the inlined variant forced by replacing ``ClosedLoop.loops_stages`` in the child (what
``usvjax.backend.loops_stages`` decides for a batch with boundaries). ``--vary
small-loop``: the rollout as ``usvjax.simulate`` builds it (``fusion_boundaries=True,
single=True``) with XLA:CPU's small-loop option (:mod:`usvjax.backend.runtime`) on and
off, "off" being ``USVJAX_XLA_DEFAULTS=0``; the latency issue's measure is ``--vary
small-loop --cases C4:SET2 --dt 2e-3 --t-final 20``. ``--vary boundaries``: as
``usvjax.simulate`` builds it, against no fusion boundaries (``fusion_boundaries=False``),
both with looped stages.

Each case and setting runs in a fresh process (no compilation cache), float64, the two
settings in turn, their order swapped every round. "forward" is the rollout's MIAC, "gradient"
that of the summed smoothed MIAC with respect to the gains.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from _fresh import fresh_row

_CHILD = r"""
import json, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import usvjax, usvjax.simulation.closed_loop as cl
ctrl, traj, stages, bounds, t_final, dt = sys.argv[1:5] + [float(x) for x in sys.argv[5:7]]
if stages != "default":
    cl.ClosedLoop.loops_stages = property(lambda self: stages == "looped")
g = usvjax.get_controller(ctrl).default_gains()
on = bounds == "simulate"  # as usvjax.simulate builds it
r = usvjax.make_rollout(ctrl, traj, dt=dt, t_final=t_final, fusion_boundaries=on, single=on,
                        abs_smoothing=(1e-4,) * 3)
v, d = usvjax.cybership2(), usvjax.disturbance()
e0, ed0 = usvjax.initial_state(traj)
row = {"controller": ctrl, "trajectory": traj}
fns = (("forward", lambda g: r(g, v, v, d, e0, ed0).miac),
       ("gradient", jax.grad(lambda g: r(g, v, v, d, e0, ed0).smooth_miac.sum())))
for name, f in fns:
    t0 = time.perf_counter()
    c = jax.jit(f).lower(g).compile()
    compile_s = time.perf_counter() - t0
    out = jax.block_until_ready(c(g))
    best = float("inf")
    for _ in range(3):
        t = time.perf_counter()
        jax.block_until_ready(c(g))
        best = min(best, time.perf_counter() - t)
    row[name] = {"compile_s": compile_s, "run_s": best,
                 "steps_per_s": round(t_final / dt) / best}
    if name == "forward":
        row["miac"] = [float(x) for x in out]
print(json.dumps(row))
"""

#: ``--vary``: the two settings, each ``(label, stages, boundaries, USVJAX_XLA_DEFAULTS)``.
SETTINGS = {
    "stages": (("inlined", "inlined", "none", None), ("looped", "looped", "none", None)),
    "small-loop": (("on", "default", "simulate", "1"), ("off", "default", "simulate", "0")),
    "boundaries": (("on", "default", "simulate", None), ("off", "default", "none", None)),
}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vary", choices=sorted(SETTINGS), default="stages")
    ap.add_argument("--cases", default="C2:SET1,C4:SET1,C4:SET2")
    ap.add_argument("--t-final", type=float, default=5.0)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--rounds", type=int, default=1)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    if not args.json:
        print(f"| case | {args.vary} | forward compile | forward steps/s | gradient compile | "
              "gradient run | MIAC x |")  # fmt: skip
        print("|---|---|---|---|---|---|---|")
    rows = []
    for n in range(args.rounds):
        for case in args.cases.split(","):
            ctrl, _, traj = case.partition(":")
            settings = SETTINGS[args.vary]
            for label, stages, bounds, defaults in settings if n % 2 == 0 else settings[::-1]:
                env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMP")}
                if defaults is not None:
                    env.pop("XLA_FLAGS", None)
                    env["USVJAX_XLA_DEFAULTS"] = defaults
                r = fresh_row(_CHILD, ctrl, traj, stages, bounds, str(args.t_final),
                              str(args.dt), label=case, env=env)  # fmt: skip
                if r is None:
                    return 2
                rows.append(r | {args.vary: label})
                if not args.json:
                    f, g = r["forward"], r["gradient"]
                    print(f"| {ctrl} {traj} | {label} | {f['compile_s']:.2f} s | "
                          f"{f['steps_per_s']:.3g} | {g['compile_s']:.2f} s | "
                          f"{g['run_s']:.3f} s | {r['miac'][0]!r} |", flush=True)  # fmt: skip
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
