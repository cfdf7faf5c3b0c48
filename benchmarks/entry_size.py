"""A compiled rollout's size and load time, with each operation located by the whole
Python stack (JAX's default, which usvjax keeps) or by its own line
(``jax_include_full_tracebacks_in_locations=False``).

    python benchmarks/entry_size.py [--cases C4:SET2,C2:SET1] [--t-final 20] [--rounds 2]

Each case and setting runs in a fresh process (no compilation cache), float64, the two
settings alternating in every round. The child compiles ``usvjax.simulate``'s program of
the case (with its history, as ``usvjax run`` and ``reproduce`` take it), serializes the
executable (what a cache entry holds, before JAX compresses it) and loads it back five
times: "load" is the best of those, the step a warm cache pays for every program. It also
times the first call (the step-size check's Jacobian, then the rollout compiled and
run) and checks that the program's results are the same bits under both settings.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from _fresh import fresh_row

_CHILD = r"""
import hashlib, json, sys, time
import jax, numpy as np
jax.config.update("jax_enable_x64", True)
jax.config.update("jax_include_full_tracebacks_in_locations", sys.argv[3] == "stack")
from jax.experimental.serialize_executable import deserialize_and_load, serialize
import usvjax
import usvjax.simulation.simulate as S

ctrl, traj, t_final = sys.argv[1], sys.argv[2], float(sys.argv[4])
caught = {}
real = S.call_in_turn
def capture(fn, *args):  # the jitted rollout and its arguments, as simulate calls it
    caught["fn"], caught["args"] = fn, args
    return real(fn, *args)
S.call_in_turn = capture
t0 = time.perf_counter()
usvjax.simulate(ctrl, traj, t_final=t_final, history=True)
first_s = time.perf_counter() - t0
fn, args = caught["fn"], caught["args"]
compiled = fn.lower(*args).compile()  # the program of that call, from jit's own cache
payload, in_tree, out_tree = serialize(compiled)
loads = []
for _ in range(5):
    t = time.perf_counter()
    loaded = deserialize_and_load(payload, in_tree, out_tree)
    loads.append(time.perf_counter() - t)
digest = hashlib.sha256()
for leaf in jax.tree_util.tree_leaves(loaded(*args)):
    digest.update(np.asarray(leaf).tobytes())
print(json.dumps({"first_call_s": first_s, "bytes": len(payload), "load_s": min(loads),
                  "results": digest.hexdigest()}))
"""

SETTINGS = ("stack", "line")


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--cases", default="C4:SET2,C2:SET1", help="CONTROLLER:TRAJECTORY,...")
    ap.add_argument("--t-final", type=float, default=20.0)
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    cases = [tuple(c.split(":")) for c in args.cases.split(",")]
    if any(len(c) != 2 for c in cases):
        ap.error("--cases: CONTROLLER:TRAJECTORY pairs, comma separated")
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("JAX_COMPILATION", "JAX_INCLUDE_FULL"))}  # fmt: skip
    rows = []
    for r in range(args.rounds):
        for ctrl, traj in cases:
            for setting in SETTINGS if r % 2 == 0 else SETTINGS[::-1]:
                row = fresh_row(_CHILD, ctrl, traj, setting, str(args.t_final),
                                label=f"{ctrl} {traj} {setting}", env=env)  # fmt: skip
                if row is None:
                    continue
                row.update(controller=ctrl, trajectory=traj, locations=setting, round=r + 1)
                rows.append(row)
                if not args.json:
                    print(f"round {r + 1} {ctrl} {traj} locations={setting:5s} "
                          f"{row['bytes'] / 1e6:6.2f} MB  load {row['load_s']:.3f} s  "
                          f"first call {row['first_call_s']:.2f} s  results {row['results'][:12]}",
                          flush=True)  # fmt: skip
    if args.json:
        print(json.dumps(rows))
    else:
        for ctrl, traj in cases:
            same = {r["results"] for r in rows
                    if (r["controller"], r["trajectory"]) == (ctrl, traj)}  # fmt: skip
            verdict = {0: "none (every run failed)", 1: "the same bits"}.get(len(same), "DIFFER")
            print(f"{ctrl} {traj}: results {verdict} under both settings")
    return rows


if __name__ == "__main__":
    sys.exit(0 if main() else 1)
