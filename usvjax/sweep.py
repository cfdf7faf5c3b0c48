"""Monte-Carlo robustness sweeps: N perturbed vessels per controller, chunked, sharded, resumable.

The engine
- draws samples from :mod:`usvjax.variation` (reproducible from (seed, index));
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

import json
import math
import os
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

from usvjax._xla import jit
from usvjax.controllers import get_controller
from usvjax.disturbances import DisturbanceParams
from usvjax.metrics import AXES
from usvjax.simulate import batch_rollouts, make_rollout
from usvjax.trajectories import get_trajectory
from usvjax.variation import PERTURBED_FIELDS, VariationSpec, sample
from usvjax.vessel import PRESETS, VesselParams, make_vessel

__all__ = ["SweepConfig", "run_sweep", "summarise", "sensitivity", "load_results"]

CONFIG_FILE = "sweep.json"
METRIC_FIELDS = ("miac", "mean_abs_tau", "max_abs_e", "diverged", "t_diverged")
DIST_FIELDS = ("dm_scale", "ds_scale")


@dataclass(frozen=True)
class SweepConfig:
    trajectory: str = "SET2"
    controllers: tuple[str, ...] = ("C2", "C3", "C4")
    n: int = 1000
    variation: VariationSpec = field(default_factory=VariationSpec)
    seed: int = 0
    chunk: int = 1024
    dt: float = 1e-3
    mode: str = "continuous"
    ts: float | None = None
    preset: str = "cybership2"
    t_final: float | None = None
    gains: dict | None = None

    def validate(self) -> SweepConfig:
        if not (isinstance(self.n, int) and self.n > 0):
            raise ValueError(f"n (number of samples) must be a positive integer, got {self.n!r}")
        if not (isinstance(self.chunk, int) and self.chunk > 0):
            raise ValueError(f"chunk must be a positive integer, got {self.chunk!r}")
        if not self.controllers:
            raise ValueError("at least one controller is needed")
        for c in self.controllers:
            get_controller(c)
        get_trajectory(self.trajectory)
        if self.preset not in PRESETS:
            raise ValueError(f"unknown preset {self.preset!r}; choose one of {sorted(PRESETS)}")
        if not isinstance(self.variation, VariationSpec):
            raise ValueError("variation must be a VariationSpec")
        return self

    def to_dict(self) -> dict:
        d = asdict(self)
        d["controllers"] = list(self.controllers)
        return d


# ------------------------------------------------------------------------------ engine


def _progress_line(done, total, rollouts, elapsed, width=30):
    frac = done / total if total else 1.0
    bar = "#" * int(frac * width) + "-" * (width - int(frac * width))
    rate = rollouts / elapsed if elapsed > 0 else 0.0
    return f"\r[{bar}] chunk {done}/{total}  {rollouts} rollouts  {rate:,.0f} rollouts/s"


def _atomic_write_bytes(path: Path, writer) -> None:
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    with open(tmp, "wb") as fh:
        writer(fh)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)


def _prepare_folder(cfg: SweepConfig, out: Path) -> None:
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".write_test-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise ValueError(f"cannot write to output folder {str(out)!r}: {err}") from None
    cfg_path = out / CONFIG_FILE
    wanted = json.loads(json.dumps(cfg.to_dict()))
    if cfg_path.exists():
        held = json.loads(cfg_path.read_text())
        if held != wanted:
            diff = sorted(k for k in set(held) | set(wanted) if held.get(k) != wanted.get(k))
            raise ValueError(
                f"{out} holds another sweep (different {', '.join(diff)}); "
                "use a new --out folder or delete the old one"
            )
    elif jax.process_index() == 0:
        _atomic_write_bytes(cfg_path, lambda fh: fh.write(json.dumps(wanted, indent=2).encode()))


def _chunk_path(out: Path, c: int) -> Path:
    return out / f"chunk_{c:05d}.npz"


def _flatten_samples(s) -> dict[str, np.ndarray]:
    flat = {
        "index": np.asarray(s.index),
        "eta0": np.asarray(s.eta0),
        "eta_dot0": np.asarray(s.eta_dot0),
    }
    for name in VesselParams._fields:
        flat[f"plant.{name}"] = np.asarray(getattr(s.plant, name))
    for name in DisturbanceParams._fields:
        flat[f"dist.{name}"] = np.asarray(getattr(s.dist, name))
    return flat


def _build(cfg: SweepConfig, mesh: Mesh):
    """Jitted sampler and per-controller batched rollouts, sharded over ``mesh``."""
    traj = get_trajectory(cfg.trajectory)
    nominal = make_vessel(cfg.preset)
    eta0, eta_dot0 = (jnp.asarray(traj.eta0, float), jnp.asarray(traj.eta_dot0, float))
    batch = NamedSharding(mesh, PartitionSpec("batch"))
    repl = NamedSharding(mesh, PartitionSpec())

    @jax.jit
    def draw(indices):
        return sample(cfg.variation, nominal, eta0, eta_dot0, cfg.seed, indices)

    runners = {}
    for name in cfg.controllers:
        controller = get_controller(name)
        overrides = (cfg.gains or {}).get(name, {})
        gains = controller.default_gains(**overrides)
        rollout = make_rollout(
            controller, traj, dt=cfg.dt, t_final=cfg.t_final, mode=cfg.mode, ts=cfg.ts
        )
        # block by block: a device's chunk runs as L2-sized blocks of rollouts
        batched = batch_rollouts(rollout, in_axes=(None, 0, None, 0, 0, 0))
        # shard_map: each device compiles the very program a single device would run on
        # one chunk, so results are bitwise independent of the device count.
        P = PartitionSpec
        per_device = jax.shard_map(
            batched,
            mesh=mesh,
            in_specs=(P(), P("batch"), P(), P("batch"), P("batch"), P("batch")),
            out_specs=P("batch"),
            check_vma=False,
        )
        fn = jit(
            per_device, in_shardings=(repl, batch, repl, batch, batch, batch), out_shardings=batch
        )
        runners[name] = (fn, gains, rollout.n_steps * rollout.substeps)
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
    """Run (or resume) a sweep into ``out``; return the summary on process 0, else None."""
    cfg.validate()
    out = Path(out)
    _prepare_folder(cfg, out)
    devices = jax.local_devices()
    mesh = Mesh(np.array(devices), ("batch",))
    n_dev = len(devices)
    n_chunks = int(math.ceil(cfg.n / cfg.chunk))
    pid, nproc = jax.process_index(), jax.process_count()
    mine = [c for c in range(n_chunks) if c % nproc == pid]
    todo = [c for c in mine if not _chunk_path(out, c).exists()]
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
            flat = _flatten_samples(s)
            metrics = {}
            for name, (fn, gains, _) in runners.items():
                m = fn(gains, s.plant, nominal, s.dist, s.eta0, s.eta_dot0)
                metrics[name] = {f: np.asarray(getattr(m, f)) for f in METRIC_FIELDS}
            for slot, c in enumerate(group):
                count = min(cfg.chunk, cfg.n - c * cfg.chunk)
                rows = slice(slot * cfg.chunk, slot * cfg.chunk + count)
                record = {k: v[rows] for k, v in flat.items()}
                for name, m in metrics.items():
                    for f, v in m.items():
                        record[f"{name}.{f}"] = v[rows]
                rollouts += count * len(runners)
                _atomic_write_bytes(_chunk_path(out, c), lambda fh, r=record: np.savez(fh, **r))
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
    _wait_for_chunks(out, n_chunks, wait_timeout_s)
    results = load_results(out, cfg)
    np.savez(out / "results.npz", **results)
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
        summary["ranking_check"] = _ranking_check(summary)
    _atomic_write_bytes(
        out / "summary.json", lambda fh: fh.write(json.dumps(summary, indent=2).encode())
    )
    if figures:
        from usvjax import sweep_plots

        sweep_plots.sweep_figures(cfg, results, summary, out)
    return summary


def _steps_per_s(cfg, rollouts, seconds):
    traj = get_trajectory(cfg.trajectory)
    t_final = traj.t_final if cfg.t_final is None else cfg.t_final
    steps = int(round(t_final / cfg.dt))
    return rollouts * steps / seconds if seconds > 0 and rollouts else None


def _wait_for_chunks(out: Path, n_chunks: int, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while True:
        missing = [c for c in range(n_chunks) if not _chunk_path(out, c).exists()]
        if not missing:
            return
        if time.monotonic() > deadline:
            raise TimeoutError(f"chunks {missing[:5]}... never appeared in {out}")
        time.sleep(0.5)


def load_results(out: str | Path, cfg: SweepConfig) -> dict[str, np.ndarray]:
    """Concatenate the chunk files of a finished sweep in sample order."""
    out = Path(out)
    n_chunks = int(math.ceil(cfg.n / cfg.chunk))
    parts = [dict(np.load(_chunk_path(out, c))) for c in range(n_chunks)]
    return {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}


# ------------------------------------------------------------------------------ summary


def _stats(values: np.ndarray) -> dict:
    ok = values[np.isfinite(values)]
    if ok.size == 0:
        return {k: None for k in ("mean", "std", "p50", "p90", "p99", "max")}
    p50, p90, p99 = np.percentile(ok, [50, 90, 99])
    return {
        "mean": float(ok.mean()),
        "std": float(ok.std()),
        "p50": float(p50),
        "p90": float(p90),
        "p99": float(p99),
        "max": float(ok.max()),
    }


def _sampled_factors(cfg: SweepConfig, results) -> dict[str, np.ndarray]:
    """Each varied parameter as sampled (plant coefficients relative to nominal)."""
    nominal = make_vessel(cfg.preset)
    factors = {}
    for name in PERTURBED_FIELDS:
        nom = float(getattr(nominal, name))
        vals = results[f"plant.{name}"]
        if np.ptp(vals) > 0:
            factors[name] = vals / nom if nom != 0 else vals
    for dname in DIST_FIELDS:
        for j, a in enumerate(AXES):
            vals = results[f"dist.{dname}"][:, j]
            if np.ptp(vals) > 0:
                factors[f"{dname}[{a}]"] = vals
    return factors


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    ra = np.argsort(np.argsort(a)).astype(float)
    rb = np.argsort(np.argsort(b)).astype(float)
    if np.std(ra) == 0 or np.std(rb) == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def summarise(cfg: SweepConfig, results: dict) -> dict:
    """Per controller and axis: mean, std, p50/p90/p99, max over non-diverged samples."""
    factors = _sampled_factors(cfg, results)
    summary: dict = {"config": cfg.to_dict(), "controllers": {}}
    for name in cfg.controllers:
        miac = results[f"{name}.miac"]
        diverged = results[f"{name}.diverged"].astype(bool)
        entry: dict = {"n": int(miac.shape[0]), "n_diverged": int(diverged.sum())}
        ok = ~diverged
        for j, a in enumerate(AXES):
            entry[a] = _stats(miac[:, j])
            corr = (
                {p: _spearman(v[ok], miac[ok, j]) for p, v in factors.items()}
                if ok.sum() > 2
                else {}
            )
            if corr:
                best = max(corr, key=lambda p: abs(corr[p]))
                entry[a]["most_influential"] = {"parameter": best, "spearman": corr[best]}
                entry[a]["spearman"] = corr
        entry["mean_abs_tau"] = {
            a: _stats(results[f"{name}.mean_abs_tau"][:, j]) for j, a in enumerate(AXES)
        }
        summary["controllers"][name] = entry
    return summary


# ------------------------------------------------------------------------- sensitivity


def sensitivity(cfg: SweepConfig) -> dict:
    """d MIAC / d theta by forward-mode autodiff through the rollout, at the nominal point.

    theta: every vessel coefficient of the true plant (the controller's model held
    fixed) and the per-axis d_m and d_s scales. Reported as normalised elasticities
    ``d log MIAC / d log theta`` (zero where theta is zero) and as raw gradients.
    """
    traj = get_trajectory(cfg.trajectory)
    nominal = make_vessel(cfg.preset)
    eta0, eta_dot0 = jnp.asarray(traj.eta0, float), jnp.asarray(traj.eta_dot0, float)
    from usvjax.disturbances import disturbance

    dist0 = disturbance(
        dm=cfg.variation.dm_scale if cfg.variation.dm else 0.0, ds=cfg.variation.ds_scale
    )
    out = {}
    for name in cfg.controllers:
        controller = get_controller(name)
        gains = controller.default_gains(**(cfg.gains or {}).get(name, {}))
        rollout = make_rollout(
            controller, traj, dt=cfg.dt, t_final=cfg.t_final, mode=cfg.mode, ts=cfg.ts
        )

        def miac_of(plant, dm_scale, ds_scale, gains=gains, rollout=rollout):
            dist = dist0._replace(dm_scale=dm_scale, ds_scale=ds_scale)
            return rollout(gains, plant, nominal, dist, eta0, eta_dot0).miac

        value = jit(miac_of)(nominal, dist0.dm_scale, dist0.ds_scale)
        jac = jit(jax.jacfwd(miac_of, argnums=(0, 1, 2)))(nominal, dist0.dm_scale, dist0.ds_scale)
        d_plant, d_dm, d_ds = jac
        value = np.asarray(value)
        per_axis = {}
        for j, a in enumerate(AXES):
            grads, elast = {}, {}
            for p in VesselParams._fields:
                g = float(np.asarray(getattr(d_plant, p))[j])
                theta = float(getattr(nominal, p))
                grads[p] = g
                elast[p] = g * theta / value[j]
            for dname, d, base in (
                ("dm_scale", d_dm, dist0.dm_scale),
                ("ds_scale", d_ds, dist0.ds_scale),
            ):
                for k, ax in enumerate(AXES):
                    g = float(np.asarray(d)[j, k])
                    grads[f"{dname}[{ax}]"] = g
                    elast[f"{dname}[{ax}]"] = g * float(base[k]) / value[j]
            per_axis[a] = {"miac": float(value[j]), "elasticity": elast, "gradient": grads}
        out[name] = per_axis
    return out


def _ranking_check(summary: dict) -> dict:
    """Does autodiff's ranking (|elasticity| x spread) agree with the sweep's |Spearman|?"""
    cfg = summary["config"]
    spreads = dict(cfg["variation"].get("per_coefficient") or {})
    rel = cfg["variation"]["relative"]
    check = {}
    for name, per_axis in summary.get("sensitivity", {}).items():
        check[name] = {}
        for a, sens in per_axis.items():
            sampled = summary["controllers"][name][a].get("spearman", {})
            params = [p for p in sampled if p in sens["elasticity"]]
            if len(params) < 2:
                continue
            predicted = np.array(
                [abs(sens["elasticity"][p]) * spreads.get(p.split("[")[0], rel) for p in params]
            )
            observed = np.array([abs(sampled[p]) for p in params])
            top_pred = params[int(np.argmax(predicted))]
            top_obs = params[int(np.argmax(observed))]
            check[name][a] = {
                "rank_correlation": _spearman(predicted, observed),
                "top_by_gradient": top_pred,
                "top_by_sweep": top_obs,
            }
    return check
