"""usvjax benchmark: throughput, XLA cost analysis, gradients, reproduce.

    usvjax bench [--json] [--quick] [--devices N]     (or: python -m usvjax.cli.bench)

Reports, on the current machine, in one run:
- rollout-steps/s of the metrics-only rollout for C2 and C4 on SET1 at several batch
  sizes, and of C4 at sea (``C4@sea``: waves, a current and sensor noise, against clean
  C4 in the same run), float64 and float32, on 1 forced host CPU device and on one per
  core (one child process per precision and device count, since both are fixed at JAX
  start-up), compile separately;
- FLOPs and transcendentals per rollout-step from XLA's cost analysis of one compiled
  RK4 step of the closed loop, at batch 1 and 2: the difference is the work each extra
  rollout adds (the rest, the reference and time-only disturbance terms, is shared by
  a batch), and the achieved fraction of a nominal CPU peak (cores x GHz x 16 double
  FLOP/cycle, AVX2 FMA) counts that per-rollout work;
- value-and-grad time and temp memory of the tuning loss on 64 SET1 rollouts, with and
  without jax.checkpoint (best of 3, alternating with the forward pass);
- the wall time of ``usvjax reproduce``.

The hand-written NumPy loop it is compared with lives with the tests and the benchmarks,
not in the package: ``python benchmarks/numpy_baseline.py`` (from a clone) times both.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import subprocess
import sys
import tempfile
import time

from usvjax.experiments.runfiles import dumps


def throughput(x64: bool, devices: int, controllers, batches, dt, t_final, repeats):
    env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}")
    env.pop("JAX_ENABLE_X64", None)
    cfg = {
        "x64": x64,
        "controllers": controllers,
        "batches": batches,
        "dt": dt,
        "t_final": t_final,
        "repeats": repeats,
    }
    proc = subprocess.run(
        [sys.executable, "-m", "usvjax.cli.bench_child", json.dumps(cfg)],
        env=env,
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr[-2000:])
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _one_step_program(controller: str, dt: float, batch: int):
    """jit(vmap(one RK4 step of the closed loop)) over ``batch`` plants, compiled."""
    import jax
    import jax.numpy as jnp

    import usvjax
    from usvjax.simulation.closed_loop import closed_loop_rhs, initial_loop_state
    from usvjax.simulation.integrator import rk4_step

    c = usvjax.get_controller(controller)
    gains, v, dist = c.default_gains(), usvjax.cybership2(), usvjax.disturbance()
    y0 = initial_loop_state(c, gains, v, usvjax.SET1(0.0), *usvjax.initial_state("SET1"))

    def step(plant, y, t):
        f = closed_loop_rhs(c, usvjax.SET1, gains, plant, v, dist)
        # stages inlined, as a batch runs them (single rollouts loop them, the same
        # arithmetic): XLA's cost analysis counts a loop's body once, not per trip
        return rk4_step(f, t, y, dt, loop_stages=False)[0]

    plants = jax.tree_util.tree_map(lambda x: jnp.stack([x] * batch), v)
    ys = jax.tree_util.tree_map(lambda x: jnp.stack([jnp.asarray(x)] * batch), y0)
    fn = jax.jit(jax.vmap(step, in_axes=(0, 0, None)))
    return fn.lower(plants, ys, jnp.asarray(0.5)).compile()


def cost_per_step(controller: str, dt: float):
    """XLA's FLOPs and transcendentals of one RK4 step, total and per batch member.

    The step is compiled for a batch of 1 and of 2: the difference is what each extra
    rollout costs (the batched work); the rest (reference, d_s, time-only terms of d_m)
    is shared by a whole batch.
    """
    costs = []
    for batch in (1, 2):
        ca = _one_step_program(controller, dt, batch).cost_analysis()
        costs.append(ca[0] if isinstance(ca, list) else ca)
    one, two = costs
    return {
        "controller": controller,
        "flops_per_step": one.get("flops"),
        "transcendentals_per_step": one.get("transcendentals"),
        "batched_flops_per_step": two.get("flops") - one.get("flops"),
        "batched_transcendentals_per_step": two.get("transcendentals") - one.get("transcendentals"),
    }


def nominal_peak_flops():
    cores = os.cpu_count() or 1
    ghz = None
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("cpu MHz"):
                ghz = float(line.split(":")[1]) / 1000
                break
    except OSError:
        pass
    ghz = ghz or 2.5
    return {"cores": cores, "ghz": ghz, "peak_flops": cores * ghz * 1e9 * 16}


def grad_cost(batch: int = 64, repeats: int = 3):
    import jax

    from tuning.loss import TuningSetup, draw_batch, make_loss
    from tuning.space import GainSpace
    from usvjax.backend import jit
    from usvjax.simulation.modes import Continuous

    sc = TuningSetup(trajectory="SET1", mode=Continuous(), dt=2e-3)
    space = GainSpace.create("C4")
    samples = draw_batch(sc, 0, batch)
    rows = []
    for ckpt in (False, True):
        loss_fn, _ = make_loss(space, sc, samples, checkpoint=ckpt)
        th = space.initial()
        fwd = jit(lambda t, f=loss_fn: f(t)[0])
        vg = jit(jax.value_and_grad(lambda t, f=loss_fn: f(t)[0]))
        out, compiled = {}, {}
        for name, fn in (("forward", fwd), ("value_and_grad", vg)):
            compiled[name] = comp = fn.lower(th).compile()
            mem = comp.memory_analysis()
            jax.block_until_ready(comp(th))
            out[name] = {"s": float("inf"), "temp_gib": mem.temp_size_in_bytes / 2**30}
        for _ in range(repeats):  # alternating, best of each: the machine drifts
            for name, comp in compiled.items():
                t = time.perf_counter()
                jax.block_until_ready(comp(th))
                out[name]["s"] = min(out[name]["s"], time.perf_counter() - t)
        rows.append(
            {
                "checkpoint": ckpt,
                "batch": batch,
                "steps": 20000,
                **out,
                "grad_over_forward": out["value_and_grad"]["s"] / out["forward"]["s"],
            }
        )
    return rows


def _sea_ratios(thr):
    clean = {(r["dtype"], r["devices"], r["batch"]): r for r in thr if r["controller"] == "C4"}
    return [
        {"dtype": r["dtype"], "devices": r["devices"], "batch": r["batch"],
         "ratio": r["rollout_steps_per_s"]
         / clean[r["dtype"], r["devices"], r["batch"]]["rollout_steps_per_s"]}
        for r in thr
        if r["controller"] == "C4@sea" and (r["dtype"], r["devices"], r["batch"]) in clean
    ]  # fmt: skip


def reproduce_wall():
    out = tempfile.mkdtemp(prefix="usvjax-bench-rep-")
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "usvjax", "reproduce", "--out", out], check=True, capture_output=True
    )
    return time.perf_counter() - t


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--quick", action="store_true", help="short horizon, fewer batch sizes")
    ap.add_argument(
        "--devices", type=int, default=None, help="most CPU devices to time (default: cores)"
    )
    args = ap.parse_args(argv)
    most = args.devices or max(1, os.cpu_count() or 1)
    import jax

    jax.config.update("jax_enable_x64", True)
    t_final = 0.5 if args.quick else 2.0  # steps per rollout: 500 or 2000
    batches = [1, 16, 256] if args.quick else [1, 16, 256, 1024, 4096]
    dt = 1e-3
    report = {"machine": {"platform": sys.platform, **nominal_peak_flops()}}
    thr = []
    for x64 in (True, False):
        for devices in sorted({1, most}):
            thr += throughput(
                x64, devices, ["C2", "C4", "C4@sea"], batches, dt, t_final,
                1 if args.quick else 2,
            )  # fmt: skip
    report["throughput"] = thr
    report["sea_over_clean"] = _sea_ratios(thr)
    report["cost"] = [cost_per_step(c, dt) for c in ("C2", "C4")]
    for c in report["cost"]:
        best = max(
            r["rollout_steps_per_s"]
            for r in thr
            if r["controller"] == c["controller"] and r["dtype"] == "float64"
        )
        c["achieved_flops"] = best * c["batched_flops_per_step"]
        c["fraction_of_peak"] = c["achieved_flops"] / report["machine"]["peak_flops"]
    report["grad"] = [] if args.quick else grad_cost()
    report["reproduce_wall_s"] = None if args.quick else reproduce_wall()

    # with --json the tables go to stderr: stdout carries the JSON alone
    with contextlib.redirect_stdout(sys.stderr if args.json else sys.stdout):
        print("rollout-steps/s (metrics-only, SET1, dt = 1e-3):")
        print("| controller | dtype | devices | batch | compile s | steps/s |")
        print("|---|---|---|---|---|---|")
        for r in thr:
            print(
                f"| {r['controller']} | {r['dtype']} | {r['devices']} | {r['batch']} | "
                f"{r['compile_s']:.1f} | {r['rollout_steps_per_s']:.3g} |"
            )
        for r in report["sea_over_clean"]:
            print(
                f"C4 at sea / clean C4, {r['dtype']}, {r['devices']} device(s), batch "
                f"{r['batch']}: {r['ratio']:.2f} of the clean throughput"
            )
        for c in report["cost"]:
            print(
                f"XLA cost {c['controller']}: {c['flops_per_step']:.0f} FLOP and "
                f"{c['transcendentals_per_step']:.0f} transcendentals per step, of which "
                f"{c['batched_flops_per_step']:.0f} FLOP and "
                f"{c['batched_transcendentals_per_step']:.0f} transcendentals per rollout "
                f"(the rest shared by a batch); {c['fraction_of_peak'] * 100:.1f} % of nominal "
                "peak"
            )
        for g in report["grad"]:
            print(
                f"value_and_grad, 64 SET1 rollouts, checkpoint={g['checkpoint']}: "
                f"{g['value_and_grad']['s']:.2f} s ({g['grad_over_forward']:.1f}x forward), "
                f"temp {g['value_and_grad']['temp_gib']:.2f} GiB"
            )
        if report["reproduce_wall_s"]:
            print(f"usvjax reproduce: {report['reproduce_wall_s']:.1f} s wall")
    if args.json:
        print(dumps(report))
    return report


if __name__ == "__main__":
    main()
