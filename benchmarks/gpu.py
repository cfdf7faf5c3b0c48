"""Accelerator benchmark: rollout throughput in float32 and float64, gradients, a big sweep.

    python benchmarks/gpu.py --out gpu.json                      (one GPU: about 5 minutes)
    python benchmarks/gpu.py --out cpu.json --batches 8 32 --steps 100 --sweep-n 64 \
        --grad-batch 8                                            (any machine, small)

Measures, on JAX's default backend (the real devices: no host-device forcing):

- rollout-steps/s of the metrics-only C2 and C4 rollouts on SET1 (dt = 1e-3) at each
  batch size, float32 and float64 (one child process per precision, since x64 is fixed
  at JAX start-up), compile time separately, best of three runs;
- the value-and-grad / forward time ratio of a mean-MIAC loss over ``--grad-batch`` C4
  rollouts (continuous SET1, checkpointed steps), per precision;
- the wall time of a ``--sweep-n`` vessel SET2 sweep of C4 in float64 (compile included),
  through :func:`usvjax.run_sweep`.

The rollouts run as one ``vmap`` over the batch on a GPU/TPU and in cache-sized blocks
on a CPU (:func:`usvjax.simulation.batching.default_block_size`), with the backend's performance
devices (:func:`usvjax.backend.devices_for`). Writes JSON (strict, ``null`` for NaN).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

_CHILD = r"""
import json, sys, time, warnings
warnings.simplefilter("ignore")
import jax
cfg = json.loads(sys.argv[1])
jax.config.update("jax_enable_x64", cfg["x64"])
import jax.numpy as jnp
import usvjax
from usvjax.simulation.batching import batch_rollouts, default_block_size
from tuning.space import GainSpace

usvjax.settle_heap()
dtype = "float64" if cfg["x64"] else "float32"
rows = []
for ctrl in ("C2", "C4"):
    roll = usvjax.make_rollout(ctrl, "SET1", dt=1e-3, t_final=cfg["steps"] * 1e-3,
                               allow_float32=True)
    c, v = usvjax.get_controller(ctrl), usvjax.cybership2()
    e0, ed0 = usvjax.initial_state("SET1")
    for B in cfg["batches"]:
        plants = jax.tree_util.tree_map(lambda x: x * jnp.linspace(0.9, 1.1, B), v)
        fn = usvjax.jit(batch_rollouts(roll, (None, 0, None, None, None, None),
                                       block_size=default_block_size()))
        args = (c.default_gains(), plants, v, usvjax.disturbance(), e0, ed0)
        t = time.perf_counter(); comp = fn.lower(*args).compile()
        compile_s = time.perf_counter() - t
        jax.block_until_ready(comp(*args))
        best = float("inf")
        for _ in range(3):
            t = time.perf_counter(); jax.block_until_ready(comp(*args))
            best = min(best, time.perf_counter() - t)
        rows.append({"controller": ctrl, "dtype": dtype, "batch": B, "compile_s": compile_s,
                     "run_s": best, "rollout_steps_per_s": B * roll.n_steps / best})

# value-and-grad of a mean-MIAC loss over a batch of plants (C4, checkpointed steps,
# per-member gain copies as the tuner uses), against its forward pass
roll = usvjax.make_rollout("C4", "SET1", dt=2e-3, t_final=cfg["steps"] * 2e-3,
                           checkpoint=True, allow_float32=True)
space = GainSpace.create("C4")
v = usvjax.cybership2()
nb = cfg["grad_batch"]
plants = jax.tree_util.tree_map(lambda x: x * jnp.linspace(0.9, 1.1, nb), v)
batched = jax.vmap(roll, in_axes=(0, 0, None, None, None, None))
e0, ed0 = usvjax.initial_state("SET1")


def loss(th):
    g = space.to_gains(th)
    copies = jax.tree_util.tree_map(lambda a: jnp.broadcast_to(a, (nb, *jnp.shape(a))), g)
    return jnp.mean(batched(copies, plants, v, usvjax.disturbance(), e0, ed0).miac)


th = space.initial()
fwd = usvjax.jit(loss).lower(th).compile()
vg = usvjax.jit(jax.value_and_grad(loss)).lower(th).compile()
jax.block_until_ready(fwd(th)); jax.block_until_ready(vg(th))
best = {"forward_s": float("inf"), "value_and_grad_s": float("inf")}
for _ in range(3):
    for name, f in (("forward_s", fwd), ("value_and_grad_s", vg)):
        t = time.perf_counter(); jax.block_until_ready(f(th))
        best[name] = min(best[name], time.perf_counter() - t)
grad = {"dtype": dtype, "batch": cfg["grad_batch"], "steps": cfg["steps"], **best,
        "ratio": best["value_and_grad_s"] / best["forward_s"]}
print(json.dumps({"rows": rows, "grad": grad}))
"""


def _child(x64: bool, cfg: dict) -> dict:
    env = dict(os.environ)
    env.pop("JAX_ENABLE_X64", None)
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, json.dumps(dict(cfg, x64=x64))],
        env=env, capture_output=True, text=True,
    )  # fmt: skip
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-3000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _sweep(n: int) -> dict:
    import jax

    jax.config.update("jax_enable_x64", True)
    import usvjax

    cfg = usvjax.SweepConfig(controllers=("C4",), n=n, trajectory="SET2")
    out = tempfile.mkdtemp(prefix="usvjax-gpu-sweep-")
    t = time.perf_counter()
    summary = usvjax.run_sweep(cfg, out, progress=False, figures=False, with_sensitivity=False)
    wall = time.perf_counter() - t
    diverged = summary["controllers"]["C4"]["n_diverged"] if summary else None
    return {"n": n, "trajectory": "SET2", "controller": "C4", "wall_s": wall,
            "diverged": diverged}  # fmt: skip


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--out", required=True, help="the JSON file to write")
    ap.add_argument("--batches", type=int, nargs="+", default=[1000, 10_000, 100_000, 1_000_000])
    ap.add_argument("--steps", type=int, default=2000, help="RK4 steps per timed rollout")
    ap.add_argument("--grad-batch", type=int, default=1024)
    ap.add_argument("--sweep-n", type=int, default=100_000)
    args = ap.parse_args(argv)
    for name in ("steps", "grad_batch", "sweep_n"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be >= 1")
    if any(b < 1 for b in args.batches):
        ap.error("--batches must be >= 1")
    cfg = {"batches": args.batches, "steps": args.steps, "grad_batch": args.grad_batch}
    t0 = time.perf_counter()
    report: dict = {"rows": [], "grad": []}
    for x64 in (True, False):
        part = _child(x64, cfg)
        report["rows"] += part["rows"]
        report["grad"].append(part["grad"])
    report["sweep"] = _sweep(args.sweep_n)
    import jax

    import usvjax
    from usvjax.experiments.runfiles import atomic_write, dumps

    report["device"] = str(jax.devices()[0])
    report["platform"] = jax.default_backend()
    report["jax"] = jax.__version__
    report["usvjax"] = usvjax.__version__
    report["wall_s"] = time.perf_counter() - t0
    atomic_write(args.out, dumps(report) + "\n")
    for r in report["rows"]:
        print(
            f"{r['controller']} {r['dtype']} batch {r['batch']}: "
            f"{r['rollout_steps_per_s']:.3g} rollout-steps/s (compile {r['compile_s']:.1f} s)",
            file=sys.stderr,
        )
    return report


if __name__ == "__main__":
    main()
