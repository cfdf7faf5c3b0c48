"""Monte-Carlo robustness sweeps: N perturbed vessels per controller, chunked, sharded, resumable.

The engine
- draws samples from :mod:`usvjax.experiments.variation` (reproducible from (seed, index));
- runs metrics-only rollouts in fixed-size chunks (bounded memory, one compilation),
  each chunk sharded over the local JAX devices along a 1-D ``"batch"`` mesh
  (on CPU, ``XLA_FLAGS=--xla_force_host_platform_device_count=N`` makes N devices);
- under ``jax.distributed`` each process takes the chunks ``c % process_count ==
  process_index`` on its own local devices, and process 0 gathers the results;
- writes each finished chunk atomically (write, then rename) beside ``sweep.json``, the
  sweep's full configuration, so re-running the same command resumes; a folder holding
  another sweep is refused.

Launch on several processes (here 2 on one machine)::

    python -c "import jax; jax.distributed.initialize('127.0.0.1:12355', 2, 0); \\
               from usvjax.cli import main; main(['sweep', ...])" &
    python -c "import jax; jax.distributed.initialize('127.0.0.1:12355', 2, 1); \\
               from usvjax.cli import main; main(['sweep', ...])"

or ``usvjax sweep ... --coordinator 127.0.0.1:12355 --num-processes 2 --process-id I``.
"""

from __future__ import annotations

import functools
import json
import math
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from usvjax._version import __version__
from usvjax.backend import jit
from usvjax.config.gains import (
    check_gains_run,
    gains_to_json,
    resolve_gains,
    validate_gain_overrides,
)
from usvjax.config.scenario import Scenario, Setting, apply_file, setting_of, tables_of
from usvjax.controllers import get_controller
from usvjax.experiments import sweep_store
from usvjax.experiments.concurrent import eigenvalues_concurrently
from usvjax.experiments.runfiles import (
    atomic_write,
    check_manifest,
    dumps,
    prepare_output_folder,
    write_json,
)
from usvjax.experiments.sweep_records import METRIC_FIELDS, flatten_samples, record_fields
from usvjax.experiments.sweep_summary import ranking_check, sensitivity, summarise
from usvjax.experiments.variation import VariationSpec, sample
from usvjax.simulation.batching import (
    batch_mesh,
    batch_rollouts,
    batch_shardings,
    default_block_size,
    shard_batch,
    shared_wave_frequencies,
)
from usvjax.simulation.modes import Continuous, Mode, check_grid, record_with_mode
from usvjax.simulation.rollout import make_rollout
from usvjax.simulation.stability import check_step_size
from usvjax.validation import dtype_name, float32_allowed, integer
from usvjax.validation import seed as check_seed
from usvjax.vessels.hull import PRESETS

__all__ = [
    "SweepConfig", "run_sweep", "summarise", "sensitivity", "load_results", "default_chunk",
]  # fmt: skip

CONFIG_FILE = "sweep.json"


#: Largest sweep and chunk accepted (a chunk's rollouts share one device's memory).
MAX_SAMPLES = 10**9
MAX_CHUNK = 2**16
_FILE_FIELDS = ("trajectory", "dt", "mode", "t_final", "gains", "controllers", "preset")


@dataclass(frozen=True)
class SweepConfig:
    """What determines a sweep's numbers (recorded in ``sweep.json`` and every chunk).

    Attributes:
        trajectory: reference trajectory name ("SET1", "SET2").
        controllers: controller labels, each run on every sample.
        n: number of sampled vessels.
        variation: the variation model (:class:`~usvjax.experiments.variation.VariationSpec`).
        seed: sample ``i`` is drawn from ``fold_in(PRNGKey(seed), i)``.
        chunk: rollouts per chunk file (at most ``n``: a larger value is cut to ``n``);
            None (default) fits the work: :func:`default_chunk` of ``n`` and the devices.
        dt, mode, t_final: the grid (:func:`usvjax.make_rollout`); ``mode`` a mode object,
            :class:`~usvjax.simulation.modes.Continuous` or ``Sampled(ts)``.
        preset: the nominal vessel, the controllers' model and the plants' centre.
        gains: per-controller overrides, ``{"C4": {"Kv": 50.0}}`` (:mod:`usvjax.config.gains`).
        file: a scenario (``usvjax sweep --scenario``; a file's tables are parsed once,
            by :meth:`validate`): its trajectory, grid, vessel, initial state, controllers
            and gains (those fields left at their defaults,
            :func:`~usvjax.config.scenario.apply_file`).
    """

    trajectory: str = "SET2"
    controllers: tuple[str, ...] = ("C2", "C3", "C4")
    n: int = 1000
    variation: VariationSpec = field(default_factory=VariationSpec)
    seed: int = 0
    chunk: int | None = None
    dt: float = 1e-3
    mode: Mode = Continuous()
    preset: str = "cybership2"
    t_final: float | None = None
    gains: dict | None = None
    file: Scenario | dict | None = None

    def setting(self) -> Setting:
        """The reference, nominal vessel and initial state (:func:`setting_of`)."""
        return setting_of(self.trajectory, self.preset, self.file)

    def validate(self) -> SweepConfig:
        """Check every field (and the RK4 step size per controller); return the run's config.

        Raises ``ValueError`` (one line naming the value) before anything is written or
        any rollout compiled; the returned config has canonical labels and ``chunk <= n``.
        It starts JAX's backend: under ``jax.distributed``, initialise that first.
        """
        self = apply_file(self, _FILE_FIELDS)
        n = integer(self.n, "n (number of samples)", minimum=1, maximum=MAX_SAMPLES)
        chunk = self.chunk
        if chunk is not None:
            chunk = min(integer(chunk, "chunk", minimum=1, maximum=MAX_CHUNK), n)
        check_seed(self.seed)
        if isinstance(self.controllers, str) or not self.controllers:
            raise ValueError(
                f"controllers must be a non-empty list of labels, got {self.controllers!r}"
            )
        controllers = tuple(get_controller(c).name for c in self.controllers)
        if len(set(controllers)) != len(controllers):
            raise ValueError(f"controllers name one twice: {list(self.controllers)}")
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; choose one of {sorted(PRESETS)}")
        traj, nominal = self.setting()[:2]
        if not isinstance(self.variation, VariationSpec):
            raise ValueError("variation must be a VariationSpec")
        gains = validate_gain_overrides(self.gains or {})
        check_gains_run(gains, controllers, "gains")
        t_final = traj.t_final if self.t_final is None else self.t_final
        mode = check_grid(self.dt, t_final, self.mode, explicit_horizon=self.t_final is not None)
        for name in controllers:
            float32_allowed(get_controller(name))
        cases = {name: resolve_gains(name, gains.get(name)) for name in controllers}
        eigenvalues_concurrently([(name, traj, g) for name, g in cases.items()], nominal)
        for name, g in cases.items():
            check_step_size(name, traj, g, nominal, self.dt, mode)
        return replace(
            self, trajectory=traj.name, mode=mode, controllers=controllers, n=n, chunk=chunk,
            gains=gains or None,
        )  # fmt: skip

    def to_dict(self) -> dict:
        d = record_with_mode(self, file=None) | {"file": tables_of(self.file)}
        d["controllers"] = list(self.controllers)
        return d

    def rollout_of(self, name: str):
        """(gains, metrics-only rollout, trajectory values) of controller ``name`` on this
        sweep's grid: the rollout is built on the trajectory's structure and takes its
        numbers (a waypoint path's) as its seventh argument, so another path of the same
        piece count and horizon compiles nothing."""
        controller = get_controller(name)
        trajectory = self.setting().trajectory
        structure = trajectory.structure()
        if self.t_final is not None:  # the path's own length is then not read
            structure = structure.with_horizon(self.t_final)
        rollout = make_rollout(
            controller, structure, dt=self.dt, t_final=self.t_final, mode=self.mode,
        )  # fmt: skip
        gains = resolve_gains(controller, (self.gains or {}).get(name))
        return gains, rollout, trajectory.values()

    def manifest(self) -> dict:
        """The recorded configuration: the fields, the resolved gains, dtype and version."""
        resolved = {
            c: gains_to_json(resolve_gains(c, (self.gains or {}).get(c))) for c in self.controllers
        }
        return json.loads(
            dumps(self.to_dict() | {"resolved_gains": resolved, "dtype": dtype_name(),
                                    "usvjax_version": __version__})
        )  # fmt: skip


def default_chunk(n: int, devices: int, most: int = 1024) -> int:
    """Rollouts per chunk when none is given: every device busy, at most ``most``.

    ``ceil(n / devices)`` for a small sweep, so that each device gets a chunk; ``most``
    for a large one (a chunk's rollouts share one device's memory and one compiled
    program; past ~1,000 a larger chunk is no faster, benchmarks/README.md).
    """
    return max(1, min(most, -(-n // devices)))


# ------------------------------------------------------------------------------ engine


def _progress_line(done, total, rollouts, elapsed, width=30):
    frac = done / total if total else 1.0
    bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
    rate = rollouts / elapsed if elapsed > 0 else 0.0
    return f"\r[{bar}] chunk {done}/{total}  {rollouts} rollouts  {rate:.3g} rollouts/s"


def _prepare_folder(cfg: SweepConfig, out: Path, mine) -> tuple[dict, list[int]]:
    """Create ``out``; refuse another sweep's manifest or chunks; then write the manifest.

    Returns the manifest and the chunks of ``mine`` still to compute. Nothing is
    written before every existing file has been checked.
    """
    prepare_output_folder(out)
    manifest = cfg.manifest()
    held = check_manifest(out / CONFIG_FILE, manifest, "sweep")
    todo = sweep_store.chunks_to_compute(out, mine, manifest, _rows_of(cfg), record_fields(cfg))
    if not held and jax.process_index() == 0:
        write_json(out / CONFIG_FILE, manifest)
    return manifest, todo


def _rows_of(cfg: SweepConfig):
    return lambda c: min(cfg.chunk, cfg.n - c * cfg.chunk)


@functools.lru_cache(maxsize=16)
def _runner(rollout, mesh: Mesh, block_size: int | None, dist_axes=0):
    """The jitted chunk program of one rollout configuration, built once per process
    (a Rollout compares by value): a resumed or repeated sweep traces nothing again.
    ``dist_axes``: the disturbances' in_axes (:func:`shared_wave_frequencies`)."""
    # block by block: a device's chunk runs as L2-sized blocks of rollouts
    axes = (None, 0, None, dist_axes, 0, 0, None)  # the last: the trajectory's values
    batched = batch_rollouts(rollout, in_axes=axes, block_size=block_size)
    # each device runs the program one device would run on one chunk
    ins, out = batch_shardings(axes, mesh)
    return jit(shard_batch(batched, axes, mesh), in_shardings=ins, out_shardings=out)


def _build(cfg: SweepConfig, mesh: Mesh):
    """The jitted sampler and each controller's (rollout, gains, steps); the chunk
    programs (:func:`_runner`) are built per disturbance layout in :func:`run_sweep`."""
    where = cfg.setting()
    nominal = where.nominal
    eta0, eta_dot0 = jnp.asarray(where.eta0, float), jnp.asarray(where.eta_dot0, float)
    batch = NamedSharding(mesh, PartitionSpec("batch"))

    def draw(indices):  # one program per structure: the spreads are its arguments
        return sample(cfg.variation, nominal, eta0, eta_dot0, cfg.seed, indices, where.actuators)

    runners = {}
    for name in cfg.controllers:
        gains, rollout, values = cfg.rollout_of(name)
        runners[name] = (rollout, gains, values)
    return draw, runners, nominal, batch


def run_sweep(
    cfg: SweepConfig,
    out: str | Path,
    *,
    progress: bool = True,
    figures: bool = True,
    with_sensitivity: bool = True,
    wait_timeout_s: float = 3600.0,
) -> dict | None:
    """Run (or resume) a sweep into ``out``; return the summary on process 0, else None.

    Everything is validated (:meth:`SweepConfig.validate`) before the folder is touched.
    Resuming adopts only chunk files of this very configuration (``sweep_store``).

    Args:
        cfg: the sweep (its ``chunk`` None: :func:`default_chunk` of n and the devices).
        out: the run folder: ``sweep.json``, ``chunk_*.npz``, ``results.npz``,
            ``summary.json`` and the figures.
        progress: a progress bar on stderr.
        figures: write the four summary figures.
        with_sensitivity: add autodiff elasticities at the nominal point
            (:func:`sensitivity`) and their agreement with the sweep's ranking.
        wait_timeout_s: under ``jax.distributed``, how long process 0 waits for the
            other processes' chunks.

    Returns:
        The summary dict (also ``summary.json``) on process 0; None on the others.

    Raises:
        ValueError: a bad configuration, an unwritable folder, or a folder holding
            another sweep's manifest or chunks (the differing keys named).
    """
    cfg = cfg.validate()
    if cfg.chunk is None:
        cfg = replace(cfg, chunk=default_chunk(cfg.n, jax.device_count()))
    out = Path(out)
    n_chunks = int(math.ceil(cfg.n / cfg.chunk))
    pid, nproc = jax.process_index(), jax.process_count()
    mine = [c for c in range(n_chunks) if c % nproc == pid]
    manifest, todo = _prepare_folder(cfg, out, mine)
    manifest_json = dumps(manifest, indent=None)
    fields = record_fields(cfg)
    devices = jax.local_devices()
    mesh = batch_mesh(devices)
    n_dev = len(devices)
    t_start = time.perf_counter()
    rollouts = 0
    if todo:
        draw, runners, nominal, batch = _build(cfg, mesh)
        if progress:
            print(
                f"sweep: {cfg.n} samples x {len(cfg.controllers)} controllers on "
                f"{cfg.trajectory}, {n_chunks} chunks of {cfg.chunk} "
                f"({len(mine) - len(todo)} already done), {n_dev} device(s), "
                f"process {pid}/{nproc}",
                file=sys.stderr,
                flush=True,
            )
        done = 0
        # Each device runs exactly one whole chunk per step: the per-device program (and so
        # every bit of every result) is the same whatever the number of devices.
        for g in range(0, len(todo), n_dev):
            group = todo[g : g + n_dev]
            slots = group + [group[-1]] * (n_dev - len(group))  # pad the last group
            indices = np.concatenate([c * cfg.chunk + np.arange(cfg.chunk) for c in slots])
            s = jax.device_put(draw(jnp.asarray(indices, jnp.int32)), batch)
            flat = flatten_samples(s, cfg.variation.sea)
            metrics = {}
            dist, dist_axes = shared_wave_frequencies(s.dist)
            for name, (rollout, gains, values) in runners.items():
                fn = _runner(rollout, mesh, default_block_size(), dist_axes)
                m = fn(gains, s.plant, nominal, dist, s.eta0, s.eta_dot0, values)
                metrics[name] = {f: np.asarray(getattr(m, f)) for f in METRIC_FIELDS}
            for slot, c in enumerate(group):
                count = min(cfg.chunk, cfg.n - c * cfg.chunk)
                rows = slice(slot * cfg.chunk, slot * cfg.chunk + count)
                record = {k: v[rows] for k, v in flat.items()}
                for name, m in metrics.items():
                    for f, v in m.items():
                        record[f"{name}.{f}"] = v[rows]
                rollouts += count * len(runners)
                sweep_store.write_chunk(out, c, record, manifest_json)
                done += 1
            if progress:
                print(
                    _progress_line(done, len(todo), rollouts, time.perf_counter() - t_start),
                    end="",
                    file=sys.stderr,
                    flush=True,
                )
        if progress:
            print(file=sys.stderr)
    compute_s = time.perf_counter() - t_start
    if pid != 0:
        return None
    sweep_store.wait_for_chunks(out, n_chunks, wait_timeout_s)
    results = sweep_store.load_chunks(out, n_chunks, manifest, _rows_of(cfg), fields)
    atomic_write(out / "results.npz", writer=lambda fh: np.savez(fh, **results))
    summary = summarise(cfg, results)
    summary["run"] = {
        "devices": n_dev,
        "processes": nproc,
        "compute_s": compute_s,
        "rollouts_this_run": rollouts,
        "rollout_steps_per_s": _steps_per_s(cfg, rollouts, compute_s),
    }
    if with_sensitivity:
        summary["sensitivity"] = sensitivity(cfg)
        summary["ranking_check"] = ranking_check(summary)
    write_json(out / "summary.json", summary)
    if figures:
        from usvjax.experiments import sweep_plots

        sweep_plots.sweep_figures(cfg, results, summary, out)
    return summary


def _steps_per_s(cfg, rollouts, seconds):
    traj = cfg.setting().trajectory
    t_final = traj.t_final if cfg.t_final is None else cfg.t_final
    steps = int(round(t_final / cfg.dt))
    return rollouts * steps / seconds if seconds > 0 and rollouts else None


def load_results(out: str | Path, cfg: SweepConfig) -> dict[str, np.ndarray]:
    """The checked chunk files of a finished sweep, concatenated in sample order.

    With ``cfg.chunk`` None (the default), the chunk size recorded in ``sweep.json``.
    """
    cfg = cfg.validate()
    if cfg.chunk is None:
        try:
            chunk = json.loads((Path(out) / CONFIG_FILE).read_text())["chunk"]
        except (OSError, ValueError, KeyError) as err:
            msg = f"cannot read the chunk size from {Path(out) / CONFIG_FILE}: {err}"
            raise ValueError(msg) from None
        cfg = replace(cfg, chunk=chunk)
    n_chunks = int(math.ceil(cfg.n / cfg.chunk))
    return sweep_store.load_chunks(
        Path(out), n_chunks, cfg.manifest(), _rows_of(cfg), record_fields(cfg)
    )
