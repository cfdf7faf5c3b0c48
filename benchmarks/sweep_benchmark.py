"""Benchmark the Monte-Carlo sweep engine: wall time, rollout-steps/s and peak memory.

Runs ``usvjax sweep`` in a fresh process per device count (the forced host device count
must be set before JAX starts), so compile time is included, as a user sees it.

    python benchmarks/sweep_benchmark.py --n 10000 --devices 1 2

Prints one line per device count and a JSON list at the end.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time


def run_once(n: int, devices: int, chunk: int, trajectory: str, controller: str, dt: float):
    out = tempfile.mkdtemp(prefix="usvjax-sweep-bench-")
    env = dict(
        os.environ,
        JAX_ENABLE_X64="1",
        XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}",
    )
    cmd = [
        sys.executable,
        "-m",
        "usvjax",
        "sweep",
        "--trajectory",
        trajectory,
        "--controllers",
        controller,
        "--n",
        str(n),
        "--chunk",
        str(chunk),
        "--dt",
        str(dt),
        "--out",
        out,
        "--no-figures",
        "--no-sensitivity",
        "--json",
    ]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(proc.stderr)
    summary = json.loads(proc.stdout)
    # ru_maxrss of the finished child, in KiB on Linux
    peak_kib = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    steps = summary["run"]["rollout_steps_per_s"] * summary["run"]["compute_s"]
    return {
        "devices": devices,
        "n": n,
        "chunk": chunk,
        "trajectory": trajectory,
        "controller": controller,
        "dt": dt,
        "wall_s": wall,
        "compute_s": summary["run"]["compute_s"],
        "rollout_steps": steps,
        "rollout_steps_per_s_wall": steps / wall,
        "peak_rss_gib_max_so_far": peak_kib / 2**20,
        "n_diverged": summary["controllers"][controller]["n_diverged"],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n", type=int, default=10000)
    ap.add_argument("--chunk", type=int, default=1024)
    ap.add_argument("--devices", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--trajectory", default="SET2")
    ap.add_argument("--controller", default="C4")
    ap.add_argument("--dt", type=float, default=1e-3)
    args = ap.parse_args()
    rows = []
    for d in args.devices:
        r = run_once(args.n, d, args.chunk, args.trajectory, args.controller, args.dt)
        rows.append(r)
        print(
            f"{d} device(s): {r['n']} {r['trajectory']} {r['controller']} rollouts, "
            f"{r['rollout_steps']:.3g} rollout-steps in {r['wall_s']:.1f} s wall "
            f"({r['rollout_steps_per_s_wall']:.3g} steps/s incl. compile), "
            f"peak RSS {r['peak_rss_gib_max_so_far']:.2f} GiB",
            flush=True,
        )
    print(json.dumps(rows, indent=2))


if __name__ == "__main__":
    main()
