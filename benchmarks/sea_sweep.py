"""A sweep at sea against the same sweep in calm water: ``run_sweep`` throughput, alternating.

    python benchmarks/sea_sweep.py [--n 512] [--rounds 3] [--components 100]

C4 on SET1 (dt = 1e-3, 2 s), variation 0.1, over every CPU core. "At sea" is the
variation model's sea (:mod:`usvjax.elements.sea_variation`): three JONSWAP sea states, each
sample with its own realisation (frequencies, phases, direction), a current of
U(0, 0.1) m/s in a uniform direction and sensor noise, as ``usvjax sweep --sea-states
0.05:1.2,0.1:1.5,0.15:1.8 --current 0:0.1 --eta-std 0.005 --eta-dot-std 0.005`` runs it.
Every round runs both sweeps into fresh folders after one warm-up each (the rollouts are
compiled once per process); the best round is the figure. Prints one JSON object.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=512)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--components", type=int, default=100)
    args = ap.parse_args(argv)
    from usvjax.devices import use_host_devices

    use_host_devices(None)
    import jax

    jax.config.update("jax_enable_x64", True)
    from usvjax.elements.sea_variation import SeaVariation
    from usvjax.experiments.sweep import SweepConfig, run_sweep
    from usvjax.experiments.variation import VariationSpec

    sea = SeaVariation(sea_states=[(0.05, 1.2), (0.1, 1.5), (0.15, 1.8)],
                       wave_components=args.components, current_speed=(0.0, 0.1),
                       eta_std=0.005, eta_dot_std=0.005)  # fmt: skip
    configs = {
        name: SweepConfig(
            trajectory="SET1",
            controllers=("C4",),
            n=args.n,
            t_final=2.0,
            variation=VariationSpec(0.1, sea=s),
        )  # fmt: skip
        for name, s in (("calm", None), ("sea", sea))
    }
    best = {name: 0.0 for name in configs}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.rounds + 1):  # round 0 compiles
            for name, cfg in configs.items():
                out = os.path.join(tmp, f"{name}{r}")
                s = run_sweep(cfg, out, progress=False, figures=False, with_sensitivity=False)
                rate = s["run"]["rollout_steps_per_s"]
                if r:
                    best[name] = max(best[name], rate)
                print(f"round {r} {name}: {rate:.3g} rollout-steps/s", file=sys.stderr)
    print(json.dumps({"devices": jax.device_count(), "n": args.n,
                      "components": args.components, "calm_steps_per_s": best["calm"],
                      "sea_steps_per_s": best["sea"],
                      "sea_over_calm": best["sea"] / best["calm"]}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
