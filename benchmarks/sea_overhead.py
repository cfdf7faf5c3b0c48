"""C4 at sea against clean C4: throughput of the metrics-only rollout, alternating.

    python benchmarks/sea_overhead.py [--rounds 5] [--batch 1024] [--float32] [--per-rollout]

"At sea" is waves (JONSWAP, 100 components), a current and sensor noise, as ``usvjax
bench``'s ``C4@sea`` row. Both programs are compiled first, then timed in alternation
(clean, sea, clean, sea, ...) over every CPU core (one forced host device per core), so
that the machine's drift hits both alike; the best of the rounds is the figure. The
target: the sea costs at most 2x (ratio >= 0.5). With ``--per-rollout`` every rollout
has its own sea (wave phases) and noise key, as a sweep over sea states would; without
it the batch shares one sea, whose terms are then computed once per step.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--float32", action="store_true")
    ap.add_argument("--per-rollout", action="store_true", help="a sea and noise per rollout")
    args = ap.parse_args(argv)
    cores = os.cpu_count() or 1
    os.environ["XLA_FLAGS"] = f"--xla_force_host_platform_device_count={cores}"
    import jax
    import jax.numpy as jnp
    import numpy as np
    from jax.sharding import Mesh, NamedSharding
    from jax.sharding import PartitionSpec as P

    jax.config.update("jax_enable_x64", not args.float32)
    import usvjax
    from usvjax.elements.sensors import sensor_noise
    from usvjax.elements.waves import wave_components

    sea = usvjax.disturbance(current=(0.1, 2.36), waves=wave_components(0.1, 1.5, 1.05, 23.8, 0),
                             noise=sensor_noise(0.01, 0.01, 0))  # fmt: skip
    mesh = Mesh(np.array(jax.devices()), ("batch",))
    roll = usvjax.make_rollout("C4", "SET1", dt=1e-3, t_final=2.0)
    d_axis, d_spec = (None, P())
    if args.per_rollout:
        # every leaf per rollout but the wave frequencies, shared (one peak period):
        # sin and cos of w_i t are then computed once per step for the whole batch
        d_axis = jax.tree_util.tree_map(lambda _: 0, sea)
        d_axis = d_axis._replace(waves=d_axis.waves._replace(omega=None))
        d_spec = jax.tree_util.tree_map(lambda a: P() if a is None else P("batch"), d_axis,
                                        is_leaf=lambda a: a is None)  # fmt: skip
    # as usvjax.experiments.sweep runs them: L2-sized blocks of rollouts within each device's share
    per_device = usvjax.batch_rollouts(roll, in_axes=(None, 0, None, d_axis, None, None))
    specs = (P(), P("batch"), P(), d_spec, P(), P())
    fn = usvjax.jit(
        jax.shard_map(per_device, mesh=mesh, in_specs=specs, out_specs=P("batch"), check_vma=False)
    )
    if args.per_rollout:

        def one(i):
            w = wave_components(0.1, 1.5, 1.05, 23.8, 0)
            phase = jax.random.uniform(jax.random.PRNGKey(i), (100,), maxval=2 * jnp.pi)
            return sea._replace(
                waves=w._replace(cos_phase=jnp.cos(phase), sin_phase=jnp.sin(phase)),
                noise=sea.noise._replace(key=jax.random.PRNGKey(i)),
            )

        sea = jax.vmap(one)(jnp.arange(args.batch))
        sea = sea._replace(waves=sea.waves._replace(omega=sea.waves.omega[0]))
    v = usvjax.cybership2()
    plants = jax.device_put(
        jax.tree_util.tree_map(lambda x: x * jnp.linspace(0.9, 1.1, args.batch), v),
        NamedSharding(mesh, P("batch")),
    )
    e0, ed0 = usvjax.initial_state("SET1")
    gains = usvjax.smc_gains()
    compiled = {}
    clean = usvjax.disturbance()
    fns = {"clean": fn, "sea": fn}
    if args.per_rollout:
        clean = jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (args.batch, *x.shape)),
                                       clean)  # fmt: skip
        per_clean = usvjax.batch_rollouts(roll, in_axes=(None, 0, None, 0, None, None))
        fns["clean"] = usvjax.jit(jax.shard_map(
            per_clean, mesh=mesh, in_specs=(P(), P("batch"), P(), P("batch"), P(), P()),
            out_specs=P("batch"), check_vma=False))  # fmt: skip
    for name, dist in (("clean", clean), ("sea", sea)):
        a = (gains, plants, v, dist, e0, ed0)
        compiled[name] = (fns[name].lower(*a).compile(), a)
        jax.block_until_ready(compiled[name][0](*a))
    best = {"clean": float("inf"), "sea": float("inf")}
    for _ in range(args.rounds):
        for name, (comp, a) in compiled.items():
            t = time.perf_counter()
            jax.block_until_ready(comp(*a))
            best[name] = min(best[name], time.perf_counter() - t)
    steps = args.batch * roll.n_steps
    out = {k: steps / s for k, s in best.items()}
    out |= {"ratio": out["sea"] / out["clean"], "batch": args.batch, "devices": cores,
            "dtype": "float32" if args.float32 else "float64", "rounds": args.rounds,
            "per_rollout": args.per_rollout}  # fmt: skip
    print(f"C4 clean {out['clean']:.3g} rollout-steps/s, at sea {out['sea']:.3g}: "
          f"{out['ratio']:.2f} of clean ({out['dtype']}, batch {args.batch}, {cores} devices)",
          file=sys.stderr)  # fmt: skip
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
