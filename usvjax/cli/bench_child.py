"""One throughput measurement of ``usvjax bench``, in a process of its own.

    python -m usvjax.cli.bench_child '{"x64": true, "controllers": ["C4", "C4@sea"], ...}'

The precision and the device count are fixed when JAX starts, so each combination runs
in a fresh process (:func:`usvjax.cli.bench.throughput` starts them); this prints one
JSON list of rows on stdout: per controller and batch, compile seconds, the best of the
repeats and rollout-steps/s. The batch runs as ``usvjax sweep`` runs it: one share per
device (:func:`usvjax.simulation.batching.shard_batch`), L2-sized blocks within it
(:func:`usvjax.simulation.batching.batch_rollouts`).
"""

from __future__ import annotations

import json
import sys
import time
import warnings

__all__ = ["main"]


def _sea():
    """ "C4@sea": C4 with waves (JONSWAP, 100 components), a current and sensor noise."""
    import usvjax
    from usvjax.elements.sensors import sensor_noise
    from usvjax.elements.waves import wave_components

    return usvjax.disturbance(current=(0.1, 2.36), waves=wave_components(0.1, 1.5, 1.05, 23.8, 0),
                              noise=sensor_noise(0.01, 0.01, 0))  # fmt: skip


def rows(cfg: dict) -> list[dict]:
    """The measurements of ``cfg`` (keys: x64, controllers, batches, dt, t_final, repeats).

    Args:
        cfg: what to measure.
    """
    import jax
    import jax.numpy as jnp

    jax.config.update("jax_enable_x64", cfg["x64"])
    import usvjax
    from usvjax.backend import jit
    from usvjax.simulation.batching import batch_mesh, batch_rollouts, batch_shardings, shard_batch

    devices = jax.devices()
    mesh = batch_mesh(devices)
    axes = (None, 0, None, None, None, None)
    ins, out = batch_shardings(axes, mesh)
    sea = _sea()
    found = []
    for ctrl in cfg["controllers"]:
        name, _, variant = ctrl.partition("@")
        c = usvjax.get_controller(name)
        # float32 rows are timed for speed; their accuracy is the tests' business
        roll = usvjax.make_rollout(c, "SET1", dt=cfg["dt"], t_final=cfg["t_final"],
                                   allow_float32=True)  # fmt: skip
        v = usvjax.cybership2()
        e0, ed0 = usvjax.initial_state("SET1")
        fn = jit(shard_batch(batch_rollouts(roll, in_axes=axes), axes, mesh),
                 in_shardings=ins, out_shardings=out)  # fmt: skip
        dist = sea if variant == "sea" else usvjax.disturbance()
        for batch in cfg["batches"]:
            if batch % len(devices):
                continue
            plants = jax.tree_util.tree_map(lambda x, b=batch: x * jnp.linspace(0.9, 1.1, b), v)
            args = (c.default_gains(), jax.device_put(plants, ins[1]), v, dist, e0, ed0)
            t = time.perf_counter()
            comp = fn.lower(*args).compile()
            compile_s = time.perf_counter() - t
            jax.block_until_ready(comp(*args))
            best = float("inf")
            for _ in range(cfg["repeats"]):
                t = time.perf_counter()
                jax.block_until_ready(comp(*args))
                best = min(best, time.perf_counter() - t)
            found.append({"controller": ctrl, "batch": batch, "devices": len(devices),
                          "dtype": "float64" if cfg["x64"] else "float32",
                          "compile_s": compile_s, "run_s": best,
                          "rollout_steps_per_s": batch * roll.n_steps / best})  # fmt: skip
    return found


def main(argv: list[str] | None = None) -> int:
    """Print the rows of the JSON configuration ``argv[0]``.

    Args:
        argv: ``[json_config]`` (default: ``sys.argv[1:]``).
    """
    argv = sys.argv[1:] if argv is None else argv
    warnings.simplefilter("ignore")
    cfg = json.loads(argv[0])
    import jax

    jax.config.update("jax_enable_x64", cfg["x64"])
    import usvjax

    usvjax.settle_heap()  # the process is the command's, as its own is (usvjax.cli.app.entry)
    print(json.dumps(rows(cfg)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
