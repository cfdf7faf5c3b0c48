"""A batch as ``usvjax sweep`` runs it (fusion boundaries, blocks, one shard per device)
with RK4's stages inlined or looped: compile time and rollout-steps/s.

    python benchmarks/batched_stages.py [--rounds 3] [--block-sizes 256] [--json]

What a batch would gain and lose if it looped its stages as a single rollout does
(``usvjax.backend.loops_stages``): the loop compiles a smaller program, the inlined
stages run faster. C2 and C4 on SET1, dt = 1e-3, 2 s, batch 1024, as many forced host
devices as cores, float64 and float32; each (round, precision, form, block size) runs in
a fresh process, alternating, and the best steps/s over the rounds is reported with
every compile time. The looped form is forced by replacing ``ClosedLoop.loops_stages``
in the child.
"""

from __future__ import annotations

import argparse
import json
import os
import sys

from _fresh import fresh_row

_CHILD = r"""
import json, os, sys, time, warnings
warnings.simplefilter("ignore")
x64, loop, block = sys.argv[1] == "1", sys.argv[2] == "1", int(sys.argv[3])
import jax, jax.numpy as jnp
jax.config.update("jax_enable_x64", x64)
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec as P
import usvjax, usvjax.simulation.closed_loop as cl
from usvjax.backend import jit
cl.ClosedLoop.loops_stages = property(lambda self: loop)
devices = jax.devices()
mesh = Mesh(np.array(devices), ("batch",))
rows = []
for name in ("C2", "C4"):
    c = usvjax.get_controller(name)
    roll = usvjax.make_rollout(c, "SET1", dt=1e-3, t_final=2.0, allow_float32=True)
    v = usvjax.cybership2()
    plants = jax.tree_util.tree_map(lambda x: x * jnp.linspace(0.9, 1.1, 1024), v)
    plants = jax.device_put(plants, NamedSharding(mesh, P("batch")))
    per_device = usvjax.batch_rollouts(roll, in_axes=(None, 0, None, None, None, None),
                                       block_size=block)
    fn = jit(jax.shard_map(per_device, mesh=mesh, in_specs=(P(), P("batch"), P(), P(), P(), P()),
                           out_specs=P("batch"), check_vma=False))
    args = (c.default_gains(), plants, v, usvjax.disturbance(), *usvjax.initial_state("SET1"))
    t0 = time.perf_counter()
    comp = fn.lower(*args).compile()
    compile_s = time.perf_counter() - t0
    jax.block_until_ready(comp(*args))
    runs = []
    for _ in range(5):
        t0 = time.perf_counter()
        jax.block_until_ready(comp(*args))
        runs.append(time.perf_counter() - t0)
    rows.append({"controller": name, "compile_s": compile_s,
                 "steps_per_s": 1024 * roll.n_steps / min(runs)})
print(json.dumps(rows))
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--block-sizes", default="256", help="comma-separated, e.g. 64,256,512")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    try:
        blocks = [int(b) for b in args.block_sizes.split(",")]
    except ValueError:
        blocks = []
    if args.rounds < 1 or not blocks or min(blocks) < 1:
        print(f"error: --rounds {args.rounds!r} and --block-sizes {args.block_sizes!r} "
              "must be positive integers", file=sys.stderr)  # fmt: skip
        return 2
    os.environ["XLA_FLAGS"] = (
        os.environ.get("XLA_FLAGS", "")
        + f" --xla_force_host_platform_device_count={os.cpu_count() or 1}"
    )
    table: dict = {}
    for _ in range(args.rounds):
        for x64 in ("1", "0"):
            for loop in ("0", "1"):
                for block in blocks:
                    label = f"x64={x64} looped={loop} block={block}"
                    rows = fresh_row(_CHILD, x64, loop, str(block), label=label)
                    if rows is None:
                        return 1
                    for r in rows:
                        key = (r["controller"], "float64" if x64 == "1" else "float32",
                               "looped" if loop == "1" else "inlined", block)  # fmt: skip
                        best = table.setdefault(key, {"steps_per_s": 0.0, "compile_s": []})
                        best["steps_per_s"] = max(best["steps_per_s"], r["steps_per_s"])
                        best["compile_s"].append(round(r["compile_s"], 2))
    if args.json:
        print(json.dumps([{"controller": k[0], "dtype": k[1], "stages": k[2], "block": k[3],
                           **v} for k, v in table.items()]))  # fmt: skip
        return 0
    print("| controller | dtype | stages | block | best steps/s | compile s (each round) |")
    print("|---|---|---|---|---|---|")
    for k in sorted(table):
        v = table[k]
        print(
            f"| {k[0]} | {k[1]} | {k[2]} | {k[3]} | {v['steps_per_s']:.3g} | "
            f"{', '.join(map(str, v['compile_s']))} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
