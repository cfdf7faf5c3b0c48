"""A robustness sweep of a path-following scenario (``usvjax sweep --scenario FILE`` with a
``[guidance]`` table): every guidance law of the file on every sampled vessel.

Sample ``i`` comes from the variation model
(:func:`usvjax.experiments.variation.sample`, the same (seed, index) draw as a tracking
sweep): the true plant's coefficients, the d_s (47) amplitude scales (times the file's
``[disturbance] ds``; path following applies d_s with the paper's zero phases), the
initial pose offsets, and with ``--current`` a current per sample. The autopilot's pole
placement uses the controllers' model (the file's ``[model]``, else its ``[vessel]``; an
MMG ship's linear model at the guidance speed) while the plant varies (an MMG ship's
mass, inertia and hull: :data:`~usvjax.experiments.variation.MMG_FIELDS`). A file's
``[environment.current]`` applies to every sample unless the sweep draws one. Sea states
and sensor noise are refused (path following models the current only), as is d_m
(44)-(46) (it is a function of tracking errors).

Per sample and law the record holds the cross-track statistics of
:class:`~usvjax.guidance.path_following.PathMetrics`; the folder, its manifest and its
chunk files behave as a tracking sweep's (``sweep_store``: resumable, nothing stale
adopted).
"""

from __future__ import annotations

import functools
import json
import math
import sys
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import NamedSharding, PartitionSpec

from usvjax._version import __version__
from usvjax.config.scenario import Scenario, as_scenario, tables_of
from usvjax.elements.current import current_velocity
from usvjax.experiments import sweep_store
from usvjax.experiments.path_run import path_grid
from usvjax.experiments.runfiles import (
    atomic_write,
    check_manifest,
    dumps,
    prepare_output_folder,
    write_json,
)
from usvjax.experiments.sweep import default_chunk
from usvjax.experiments.sweep_summary import stats
from usvjax.experiments.variation import VariationSpec, sample, varied_fields
from usvjax.guidance.path_following import GuidanceSpec, follow_path, path_of
from usvjax.simulation.batching import batch_mesh, batch_shardings, shard_batch
from usvjax.validation import dtype_name, integer
from usvjax.validation import seed as check_seed

__all__ = ["PathSweepConfig", "run_path_sweep", "PATH_FIELDS", "print_path_table",
           "check_path_variation"]  # fmt: skip

PATH_FIELDS = ("mean_abs_cross_track", "max_abs_cross_track", "final_abs_cross_track",
               "mean_abs_tau", "diverged", "t_diverged")  # fmt: skip
_CROSS = PATH_FIELDS[:3]


@dataclass(frozen=True)
class PathSweepConfig:
    """What determines a path-following sweep's numbers (recorded in ``sweep.json``).

    Attributes:
        file: the scenario, with ``[guidance]`` (a file's tables are parsed once, by
            :meth:`validate`).
        n: number of sampled vessels.
        variation: the variation model (its sea may hold a current only).
        seed: sample ``i`` is drawn from ``fold_in(PRNGKey(seed), i)``.
        chunk: rollouts per chunk file; None: ``ceil(n / devices)``, at most 1,024.
    """

    file: Scenario | dict
    n: int = 1000
    variation: VariationSpec = field(default_factory=VariationSpec)
    seed: int = 0
    chunk: int | None = None

    def validate(self) -> PathSweepConfig:
        """Check every field; return the config with ``chunk <= n`` (if given)."""
        if not isinstance(self.file, (dict, Scenario)):
            raise ValueError("a path-following sweep needs a scenario file with [guidance]")
        sc = as_scenario(self.file)
        if sc.guidance is None:
            raise ValueError("a path-following sweep needs a scenario file with [guidance]")
        n = integer(self.n, "n (number of samples)", minimum=1, maximum=10**9)
        check_seed(self.seed)
        check_path_variation(self.variation, sc)
        chunk = self.chunk
        if chunk is not None:
            chunk = min(integer(chunk, "chunk", minimum=1, maximum=2**16), n)
        return replace(self, file=sc, n=n, chunk=chunk)

    def manifest(self) -> dict:
        """The recorded configuration: the fields, dtype and version."""
        d = asdict(replace(self, file=None)) | {
            "file": tables_of(self.file), "what": "path-following sweep",
            "dtype": dtype_name(), "usvjax_version": __version__}  # fmt: skip
        return json.loads(dumps(d))


def check_path_variation(variation: VariationSpec, sc) -> None:
    """Refuse what the variation model may draw but path following does not model.

    Args:
        variation: the variation model.
        sc: the checked :class:`~usvjax.config.scenario.Scenario`.
    """
    if not isinstance(variation, VariationSpec):
        raise ValueError("variation must be a VariationSpec")
    sea = variation.sea
    if sea is not None and (sea.has_waves or sea.has_noise):
        raise ValueError("--sea-states and sensor noise are not drawn in a path-following "
                         "sweep: give the sea and the sensors in the scenario file")  # fmt: skip
    if sea is not None and sea.has_current and sc.current[0] > 0:
        raise ValueError("both the file's [environment.current] and --current set the "
                         "current; give one")  # fmt: skip
    if variation.nonlinear_damping:
        raise ValueError("--nonlinear-damping does not apply with [guidance]")
    foreign = sorted(set(variation.per_coefficient) - set(varied_fields(sc.plant)))
    if foreign:
        raise ValueError(f"per_coefficient names {foreign}, which this vessel type does not "
                         f"vary (it varies {list(varied_fields(sc.plant))})")  # fmt: skip
    if variation.dm_scale != 1.0:
        raise ValueError("--dm-scale does not apply with [guidance]: d_m (44)-(46) is a "
                         "function of tracking errors, which path following has not")  # fmt: skip
    if any(variation.eta_dot0_offset):
        raise ValueError("eta_dot0_offset does not apply with [guidance] (a run starts "
                         "at the guidance speed)")  # fmt: skip


def _record_fields(kinds, plant) -> list[str]:
    fields = ["index", "eta0", "current"] + [f"plant.{n}" for n in type(plant)._fields]
    fields += ["dist.ds_scale"]
    return fields + [f"{k}.{f}" for k in kinds for f in PATH_FIELDS]


def _program(cfg: PathSweepConfig):
    """``(runs, draw, n_steps)``: each law's batched run (the file's numbers bound), the
    sampler and the grid's RK4 steps."""
    sc = as_scenario(cfg.file)
    traj = sc.source["trajectory"]
    path = path_of(traj["points"], closed=traj.get("closed", False))
    n_steps, mode = path_grid(sc, path)
    start = (float(path.start[0, 0]), float(path.start[0, 1]), float(path.course[0]))
    eta0 = jnp.asarray(sc.eta0 or start, dtype=float)
    file_current = jnp.asarray(current_velocity(*sc.current), dtype=float)

    def draw(indices):  # one program per structure: the spreads are its arguments
        s = sample(cfg.variation, sc.plant, eta0, jnp.zeros(3), cfg.seed, indices)
        v_c = s.dist.current if s.dist.current is not None else jnp.broadcast_to(
            jnp.stack(list(file_current)), (indices.shape[0], 3))  # fmt: skip
        return s, v_c

    programs = _runs(tuple(spec.kind for spec in sc.guidance), sc.dt, n_steps, mode)
    shared = (path, sc.model, sc.dist)
    runs = {}
    for spec in sc.guidance:
        runs[spec.kind] = functools.partial(programs[spec.kind], spec.numbers(), *shared)
    return runs, draw, n_steps


@functools.lru_cache(maxsize=16)
def _runs(kinds: tuple[str, ...], dt: float, n_steps: int, mode) -> dict:
    """``{kind: run(numbers, path, model, dist, plants, ds_scales, currents, eta0s)}``: the
    batched runs of each law, one program per law, grid and mode, the guidance numbers,
    the path, the model and the file's sea their arguments (another lookahead or a moved
    waypoint compiles nothing)."""

    def one(kind, numbers, path, model, dist, plant, ds_scale, v_c, e0):
        # follow_path takes the current as (speed, direction); the spec's numbers are
        # replaced by the traced ones (``tuned``)
        current = (jnp.hypot(v_c[0], v_c[1]), jnp.arctan2(v_c[1], v_c[0]))
        return follow_path(plant, path, GuidanceSpec(kind), dt=dt, n_steps=n_steps,
                           current=current, ds_scale=ds_scale * dist.ds_scale, eta0=e0,
                           model=model, dist=dist, mode=mode, tuned=numbers)  # fmt: skip

    # the batch split over the devices as every batched program is (usvjax.simulation.batching)
    mesh, axes = batch_mesh(), (None, None, None, None, 0, 0, 0, 0)
    ins, out = batch_shardings(axes, mesh)
    return {kind: jax.jit(shard_batch(jax.vmap(functools.partial(one, kind), in_axes=axes),
                                      axes, mesh), in_shardings=ins, out_shardings=out)
            for kind in kinds}  # fmt: skip


def run_path_sweep(
    cfg: PathSweepConfig, out: str | Path, *, progress: bool = True, figures: bool = True
) -> dict:
    """Run (or resume) a path-following sweep into ``out``; return its summary.

    Args:
        cfg: the sweep.
        out: the run folder (``sweep.json``, ``chunk_*.npz``, ``results.npz``,
            ``summary.json``, ``cross_track.png``).
        progress: a progress line on stderr.
        figures: write the figure.
    """
    cfg = cfg.validate()
    if cfg.chunk is None:
        cfg = replace(cfg, chunk=default_chunk(cfg.n, jax.device_count()))
    out = Path(out)
    runs, draw, n_steps = _program(cfg)
    kinds = list(runs)
    fields = _record_fields(kinds, as_scenario(cfg.file).plant)
    n_chunks = math.ceil(cfg.n / cfg.chunk)

    def rows_of(c):
        return min(cfg.chunk, cfg.n - c * cfg.chunk)

    prepare_output_folder(out)
    manifest = cfg.manifest()
    held = check_manifest(out / "sweep.json", manifest, "sweep")
    todo = sweep_store.chunks_to_compute(out, range(n_chunks), manifest, rows_of, fields)
    if not held:
        write_json(out / "sweep.json", manifest)
    manifest_json = dumps(manifest, indent=None)
    t0, rollouts = time.perf_counter(), 0
    devices = jax.local_devices()
    batch = NamedSharding(batch_mesh(devices), PartitionSpec("batch"))
    for done, c in enumerate(todo, 1):
        rows = rows_of(c)
        # padded to a whole number of rows per device (the last index repeated), so that
        # every device runs its share of the chunk; the padding is dropped below
        padded = -(-rows // len(devices)) * len(devices)
        indices = c * cfg.chunk + np.minimum(np.arange(padded), rows - 1)
        s, v_c = jax.device_put(draw(jnp.asarray(indices, jnp.int32)), batch)
        keep = slice(0, rows)
        record = {"index": np.asarray(s.index)[keep], "eta0": np.asarray(s.eta0)[keep],
                  "current": np.asarray(v_c)[keep],
                  "dist.ds_scale": np.asarray(s.dist.ds_scale)[keep]}  # fmt: skip
        for name in type(s.plant)._fields:
            record[f"plant.{name}"] = np.asarray(getattr(s.plant, name))[keep]
        for kind, run in runs.items():
            m = run(s.plant, s.dist.ds_scale, v_c, s.eta0)
            for f in PATH_FIELDS:
                record[f"{kind}.{f}"] = np.asarray(getattr(m, f))[keep]
        sweep_store.write_chunk(out, c, record, manifest_json)
        rollouts += rows * len(runs)
        if progress:
            rate = rollouts * n_steps / (time.perf_counter() - t0)
            print(f"\rpath sweep: chunk {done}/{len(todo)}  {rollouts} runs  "
                  f"{rate:.3g} steps/s", end="", file=sys.stderr, flush=True)  # fmt: skip
    if progress and todo:
        print(file=sys.stderr)
    results = sweep_store.load_chunks(out, n_chunks, manifest, rows_of, fields)
    atomic_write(out / "results.npz", writer=lambda fh: np.savez(fh, **results))
    summary = _summarise(cfg, kinds, results)
    write_json(out / "summary.json", summary)
    if figures:
        _figure(kinds, results, out / "cross_track.png")
    return summary


def _summarise(cfg: PathSweepConfig, kinds, results: dict) -> dict:
    summary = {"config": cfg.manifest(), "guidance": {}}
    for kind in kinds:
        div = results[f"{kind}.diverged"].astype(bool)
        entry = {"n": int(div.size), "n_diverged": int(div.sum())}
        for f in _CROSS:
            entry[f] = stats(results[f"{kind}.{f}"])
        summary["guidance"][kind] = entry
    return summary


def print_path_table(summary: dict) -> None:
    """Print a path-following sweep's summary as a Markdown table (stdout).

    Args:
        summary: :func:`run_path_sweep`'s dict.
    """
    print("| guidance | cross-track [m] | mean | p50 | p90 | max | diverged |")
    print("|---|---|---|---|---|---|---|")
    for kind, e in summary["guidance"].items():
        for f in _CROSS:
            cells = ["n/a" if e[f][k] is None else f"{e[f][k]:.3e}"
                     for k in ("mean", "p50", "p90", "max")]  # fmt: skip
            label = f.replace("_abs_cross_track", "")
            print(f"| {kind.upper()} | {label} | " + " | ".join(cells) +
                  f" | {e['n_diverged']}/{e['n']} |")  # fmt: skip


def _figure(kinds, results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from usvjax.experiments.runfiles import save_figure

    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for kind in kinds:
        for ax, f in zip(axes, ("mean_abs_cross_track", "final_abs_cross_track"), strict=True):
            v = np.sort(results[f"{kind}.{f}"][np.isfinite(results[f"{kind}.{f}"])])
            ax.step(v, np.arange(1, v.size + 1) / max(v.size, 1), where="post",
                    label=kind.upper())  # fmt: skip
            ax.set(xscale="log", xlabel=f"{f.replace('_', ' ')} [m]", ylabel="fraction of vessels")
            ax.grid(alpha=0.3, which="both")
    axes[0].legend()
    fig.suptitle(f"path following over {len(results['index'])} vessels")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
