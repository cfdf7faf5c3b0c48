"""A single rollout with XLA:CPU's small-loop option (``usvjax.backend.runtime``) on and
off: rollout-steps/s of the forward pass, and compile and run time of the gradient.

    python benchmarks/small_loop.py [--cases C4:SET2,C2:SET1] [--t-final 20] [--rounds 2]

Each case and setting runs in a fresh process (no compilation cache), float64, dt =
2e-3 (the latency issue's measure: one C4 rollout on SET2), alternating on and off in
every round; "off" is ``USVJAX_XLA_DEFAULTS=0``. The forward pass is the rollout's
metrics (``usvjax.make_rollout``, as ``usvjax.simulate`` runs it), best of 3 runs; the
gradient is that of the summed smoothed MIAC with respect to the gains.
"""

from __future__ import annotations

import argparse
import os
import sys

from _fresh import fresh_row

_CHILD = r"""
import json, os, sys, time
import jax
jax.config.update("jax_enable_x64", True)
import usvjax
ctrl, traj, t_final, dt = sys.argv[1], sys.argv[2], float(sys.argv[3]), 2e-3
g = usvjax.get_controller(ctrl).default_gains()
r = usvjax.make_rollout(ctrl, traj, dt=dt, t_final=t_final, fusion_boundaries=False,
                        abs_smoothing=(1e-4,) * 3)
v, d = usvjax.cybership2(), usvjax.disturbance()
e0, ed0 = usvjax.initial_state(traj)
row = {"flags": os.environ.get("XLA_FLAGS", "")}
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="C4:SET2,C2:SET1")
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    args = ap.parse_args(argv)
    print("| case | option | forward compile | forward steps/s | gradient compile | "
          "gradient run | MIAC x |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for _ in range(args.rounds):
        for case in args.cases.split(","):
            ctrl, _, traj = case.partition(":")
            for setting in ("1", "0"):
                env = {k: v for k, v in os.environ.items() if not k.startswith("JAX_COMP")}
                env.pop("XLA_FLAGS", None)
                env["USVJAX_XLA_DEFAULTS"] = setting
                r = fresh_row(_CHILD, ctrl, traj, str(args.t_final), label=case, env=env)
                if r is None:
                    return 2
                f, g = r["forward"], r["gradient"]
                print(f"| {ctrl} {traj} | {'on' if setting == '1' else 'off'} | "
                      f"{f['compile_s']:.2f} s | {f['steps_per_s']:.3g} | "
                      f"{g['compile_s']:.2f} s | {g['run_s']:.3f} s | {r['miac'][0]!r} |",
                      flush=True)  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
