"""How much tracing a batched workload does: primitives batched by ``vmap`` and equations
traced, counted (not timed, so the machine's load does not move them).

    python benchmarks/trace_work.py [--baseline DIR] [--cache DIR]

Two workloads, each in a fresh process: the small tuning run of notebook 03
(``tuning.tune("C4", method="compare", iters=3, batch=4)``, SET1, 1 s: value and gradient
over a batch, CMA-ES and random search over a population of it) and an 8-vessel sweep of
C2 and C4 on SET2, 2 s (``usvjax.experiments.sweep.run_sweep``). The child counts the
calls of JAX's ``BatchTrace.process_primitive`` and ``DynamicJaxprTrace``'s equations,
with the step-size check's stored results off (``usvjax.backend.memo``), so that every
run traces the same. ``--baseline DIR`` runs the same children with ``PYTHONPATH=DIR``
(another checkout). ``--cache`` is the compilation cache the children share (default: a
folder under the system's temporary directory), which spares the compilation and changes
no count.
"""

from __future__ import annotations

import argparse
import os
import tempfile
from pathlib import Path

from _fresh import fresh_row

_CHILD = r"""
import json, sys, tempfile, warnings
warnings.simplefilter("ignore")
import jax
jax.config.update("jax_enable_x64", True)
from jax._src.interpreters import batching, partial_eval as pe
counts = {"batched": 0, "traced": 0}
def counting(cls, name, key):
    original = getattr(cls, name)
    def wrapper(self, *a, **k):
        counts[key] += 1
        return original(self, *a, **k)
    setattr(cls, name, wrapper)
counting(batching.BatchTrace, "process_primitive", "batched")
counting(pe.DynamicJaxprTrace, "default_process_primitive", "traced")
import usvjax
from usvjax.backend import memo
memo.results_folder = lambda: None
usvjax.enable_compilation_cache(sys.argv[2])
if sys.argv[1] == "tune":
    import tuning
    setup = tuning.TuningSetup(trajectory="SET1", mode=usvjax.Sampled(0.01), dt=2e-3,
                               t_final=1.0)
    tuning.tune("C4", scenario=setup, method="compare", iters=3, batch=4, heldout=8,
                seed=0, figures=False, progress=False)
else:
    from usvjax.experiments.sweep import SweepConfig, run_sweep
    cfg = SweepConfig(n=8, controllers=("C2", "C4"), trajectory="SET2", t_final=2.0)
    run_sweep(cfg, tempfile.mkdtemp(), progress=False, figures=False,
              with_sensitivity=False)
print(json.dumps(counts))
"""

_WORKLOADS = {"tune": "tuning, notebook 03's small run", "sweep": "sweep, 8 vessels, C2 and C4"}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", help="another checkout, run with PYTHONPATH=DIR")
    parser.add_argument("--cache", help="the children's compilation cache folder")
    args = parser.parse_args(argv)
    cache = args.cache or str(Path(tempfile.gettempdir()) / "usvjax_trace_work_cache")
    checkouts = [("this", None)] + ([("baseline", args.baseline)] if args.baseline else [])
    print("| workload | checkout | batched primitives | traced equations |")
    print("|---|---|---|---|")
    for work, label in _WORKLOADS.items():
        for name, path in checkouts:
            env = dict(os.environ)
            if path is not None:
                env["PYTHONPATH"] = str(Path(path).resolve())
            row = fresh_row(_CHILD, work, cache, label=f"{work} {name}", env=env,
                            cwd=path)  # fmt: skip
            if row is not None:
                print(f"| {label} | {name} | {row['batched']:,} | {row['traced']:,} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
