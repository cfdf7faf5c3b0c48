"""The hand-written NumPy loop against usvjax's rollouts, timed in one run.

    python benchmarks/numpy_baseline.py [--batch 1024] [--repeats 3] [--t-final 2]

For C2 and C4 on SET1 (dt = 1e-3, float64): rollout-steps/s of the independent NumPy
loop (``benchmarks/numpy_loop.py``, one rollout in Python, best of the repeats), and of
usvjax's metrics-only rollout at batch 1 on one device and at ``--batch`` on one device per core
(the same child as ``usvjax bench``, :mod:`usvjax.cli.bench_child`, best of its
repeats, compile apart); the ratios are the speed-ups a user sees from the hand-written
loop they would otherwise write.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from numpy_loop import Sim  # noqa: E402

from usvjax.cli.bench import throughput  # noqa: E402

CONTROLLERS = ("C2", "C4")
DT = 1e-3


def numpy_steps_per_s(controller: str, t_final: float, repeats: int) -> float:
    """The NumPy loop's rollout-steps/s on SET1, best of ``repeats``."""
    walls = []
    for _ in range(repeats):
        sim = Sim(controller, "SET1")
        t = time.perf_counter()
        sim.run_continuous(DT, t_final)
        walls.append(time.perf_counter() - t)
    return round(t_final / DT) / min(walls)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--batch", type=int, default=1024, help="the batched row's size (1024)")
    ap.add_argument("--repeats", type=int, default=3, help="timed runs per figure (3)")
    ap.add_argument("--t-final", type=float, default=2.0, help="horizon [s] (2)")
    ap.add_argument("--json", action="store_true", help="print the rows as JSON only")
    args = ap.parse_args(argv)
    devices = max(1, os.cpu_count() or 1)
    # batch 1 on one device (a share per device needs a batch of at least the devices)
    jax_rows = throughput(True, 1, list(CONTROLLERS), [1], DT, args.t_final, args.repeats)
    jax_rows += throughput(True, devices, list(CONTROLLERS), [args.batch], DT, args.t_final,
                           args.repeats)  # fmt: skip
    rows = []
    for c in CONTROLLERS:
        numpy = numpy_steps_per_s(c, args.t_final, args.repeats)
        by_batch = {r["batch"]: r["rollout_steps_per_s"] for r in jax_rows if r["controller"] == c}
        rows.append({"controller": c, "numpy_steps_per_s": numpy,
                     "jax_single_steps_per_s": by_batch[1],
                     "jax_batched_steps_per_s": by_batch[args.batch], "batch": args.batch,
                     "devices": devices, "single_over_numpy": by_batch[1] / numpy,
                     "batched_over_numpy": by_batch[args.batch] / numpy})  # fmt: skip
    if args.json:
        print(json.dumps(rows))
        return 0
    print(f"SET1, dt = {DT:g}, {args.t_final:g} s, float64, best of {args.repeats}; "
          f"batched on {devices} device(s)")  # fmt: skip
    print(
        f"| controller | NumPy loop steps/s | usvjax batch 1 | x | usvjax batch {args.batch} | x |"
    )
    print("|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['controller']} | {r['numpy_steps_per_s']:.3g} | "
              f"{r['jax_single_steps_per_s']:.3g} | {r['single_over_numpy']:.0f} | "
              f"{r['jax_batched_steps_per_s']:.3g} | {r['batched_over_numpy']:.0f} |")  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
