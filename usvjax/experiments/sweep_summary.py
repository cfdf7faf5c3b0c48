"""A sweep's summary: per-controller statistics, Spearman influence, autodiff sensitivity."""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.backend import jit
from usvjax.elements.plant import disturbance
from usvjax.experiments.variation import PERTURBED_FIELDS
from usvjax.simulation.metrics import AXES
from usvjax.vessels.hull import VesselParams

__all__ = ["summarise", "stats", "sampled_factors", "by_sea_state", "sensitivity", "ranking_check",
           "print_table", "DIST_FIELDS"]  # fmt: skip

DIST_FIELDS = ("dm_scale", "ds_scale")


# ------------------------------------------------------------------------------ summary


def stats(values: np.ndarray) -> dict:
    """mean, std, p50, p90, p99 and max of the finite ``values`` (None for each if none).

    Args:
        values: a 1-D array.
    """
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


def sampled_factors(cfg, results) -> dict[str, np.ndarray]:
    """Each varied parameter as sampled (plant coefficients relative to nominal), the
    values the Spearman influence is computed on.

    Args:
        cfg: the validated sweep.
        results: its records.
    """
    nominal = cfg.setting().nominal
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
    # the sea's draws (usvjax.elements.sea_variation), where the sweep has them
    sea = {"hs": results.get("hs"), "noise_level": results.get("noise_level")}
    if "current" in results:
        sea["current_speed"] = np.hypot(results["current"][:, 0], results["current"][:, 1])
    factors.update({k: v for k, v in sea.items() if v is not None and np.ptp(v) > 0})
    return factors


def _axis_values(values: np.ndarray, fn) -> list:
    """``fn`` of each axis's finite values (None where there are none)."""
    out = []
    for j in range(values.shape[1]):
        ok = values[np.isfinite(values[:, j]), j]
        out.append(float(fn(ok)) if ok.size else None)
    return out


def by_sea_state(cfg, results: dict) -> list | None:
    """Per sea state and controller: the samples, divergences, mean and p90 MIAC per axis
    and the mean time in saturation per axis; None without sea states.

    Args:
        cfg: the validated sweep.
        results: its records (:func:`~usvjax.experiments.sweep.load_results`).
    """
    sea = cfg.variation.sea
    if sea is None or not sea.has_waves:
        return None
    rows = []
    for j, (hs, tp) in enumerate(sea.sea_states):
        mask = results["sea_state"] == j
        row = {"sea_state": j, "hs": hs, "tp": tp, "n": int(mask.sum()), "controllers": {}}
        for name in cfg.controllers:
            miac = results[f"{name}.miac"][mask]
            row["controllers"][name] = {
                "n_diverged": int(results[f"{name}.diverged"][mask].astype(bool).sum()),
                "miac_mean": _axis_values(miac, np.mean),
                "miac_p90": _axis_values(miac, lambda v: np.percentile(v, 90)),
                "saturated_fraction_mean": _axis_values(
                    results[f"{name}.saturated_fraction"][mask], np.mean
                ),
            }
        rows.append(row)
    return rows


def _spearman(a: np.ndarray, b: np.ndarray) -> float:
    ra = np.argsort(np.argsort(a)).astype(float)
    rb = np.argsort(np.argsort(b)).astype(float)
    if np.std(ra) == 0 or np.std(rb) == 0:
        return 0.0
    return float(np.corrcoef(ra, rb)[0, 1])


def summarise(cfg, results: dict) -> dict:
    """Per controller and axis: mean, std, p50/p90/p99, max over non-diverged samples."""
    factors = sampled_factors(cfg, results)
    summary: dict = {"config": cfg.to_dict(), "controllers": {}}
    for name in cfg.controllers:
        miac = results[f"{name}.miac"]
        diverged = results[f"{name}.diverged"].astype(bool)
        entry: dict = {"n": int(miac.shape[0]), "n_diverged": int(diverged.sum())}
        ok = ~diverged
        for j, a in enumerate(AXES):
            entry[a] = stats(miac[:, j])
            corr = (
                {p: _spearman(v[ok], miac[ok, j]) for p, v in factors.items()}
                if ok.sum() > 2
                else {}
            )
            if corr:
                best = max(corr, key=lambda p: abs(corr[p]))
                entry[a]["most_influential"] = {"parameter": best, "spearman": corr[best]}
                entry[a]["spearman"] = corr
        for key in ("mean_abs_tau", "saturated_fraction"):
            entry[key] = {a: stats(results[f"{name}.{key}"][:, j]) for j, a in enumerate(AXES)}
        summary["controllers"][name] = entry
    seas = by_sea_state(cfg, results)
    if seas is not None:
        summary["sea_states"] = seas
    return summary


# ------------------------------------------------------------------------- sensitivity


@functools.lru_cache(maxsize=32)
def _sensitivity_programs(rollout):
    """MIAC and its forward-mode Jacobian in (plant, d_m scales, d_s scales), one program
    each per rollout: the gains, the vessels, the sea, the start and the path's numbers
    are their arguments, so that another sweep of the same structure compiles nothing."""

    def miac_of(plant, dm_scale, ds_scale, gains, model, dist0, eta0, eta_dot0, values):
        dist = dist0._replace(dm_scale=dm_scale, ds_scale=ds_scale)
        return rollout(gains, plant, model, dist, eta0, eta_dot0, values).miac

    return jit(miac_of), jit(jax.jacfwd(miac_of, argnums=(0, 1, 2)))


def sensitivity(cfg) -> dict:
    """d MIAC / d theta by forward-mode autodiff through the rollout, at the nominal point.

    theta: every vessel coefficient of the true plant (the controller's model held
    fixed) and the per-axis d_m and d_s scales, in calm water (no sea of the variation
    model) with the scenario file's actuators, if any. Reported as normalised elasticities
    ``d log MIAC / d log theta`` (zero where theta is zero) and as raw gradients.

    Args:
        cfg: a validated :class:`~usvjax.experiments.sweep.SweepConfig` (its trajectory,
            grid and controllers).
    """
    _, nominal, eta0, eta_dot0, actuators = cfg.setting()
    eta0, eta_dot0 = jnp.asarray(eta0, float), jnp.asarray(eta_dot0, float)
    dist0 = disturbance(
        dm=cfg.variation.dm_scale if cfg.variation.dm else 0.0, ds=cfg.variation.ds_scale
    )
    if actuators is not None:  # the file's actuators, as every sample has them
        dist0 = actuators._replace(dm_scale=dist0.dm_scale, ds_scale=dist0.ds_scale,
                                   ds_phase=dist0.ds_phase)  # fmt: skip
    out = {}
    for name in cfg.controllers:
        gains, rollout, values = cfg.rollout_of(name)
        value_of, jacobian_of = _sensitivity_programs(rollout)
        at = (nominal, dist0.dm_scale, dist0.ds_scale, gains, nominal, dist0, eta0, eta_dot0,
              values)  # fmt: skip
        value = value_of(*at)
        d_plant, d_dm, d_ds = jacobian_of(*at)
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


def ranking_check(summary: dict) -> dict:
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


def print_table(summary: dict) -> None:
    """Print a sweep summary as a Markdown table (stdout), and the run's throughput.

    Args:
        summary: :func:`summarise`'s dict with the run's figures (``summary.json``).
    """
    print("| controller | axis | mean | p50 | p90 | p99 | max | diverged |")
    print("|---|---|---|---|---|---|---|---|")
    for name, entry in summary["controllers"].items():
        for a in AXES:
            s = entry[a]
            cells = [
                "n/a" if s[k] is None else f"{s[k]:.3e}"
                for k in ("mean", "p50", "p90", "p99", "max")
            ]
            print(f"| {name} | {a} | " + " | ".join(cells) + f" | {entry['n_diverged']} |")
    if summary.get("sea_states"):
        _print_sea_states(summary["sea_states"])
    run = summary.get("run", {})
    if run.get("rollout_steps_per_s"):
        print(
            f"\n{run['rollouts_this_run']} rollouts in {run['compute_s']:.1f} s "
            f"({run['rollout_steps_per_s']:.3g} rollout-steps/s, {run['devices']} device(s))"
        )


def _print_sea_states(rows: list) -> None:
    from usvjax.simulation.metrics import format_value

    print("\n| sea state | Hs [m] | Tp [s] | controller | mean MIAC x, y, psi | "
          "time saturated X, Y, N | diverged |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        for name, c in row["controllers"].items():
            miac = ", ".join(format_value(v) for v in c["miac_mean"])
            fractions = c["saturated_fraction_mean"]
            sat = ", ".join("n/a" if v is None else f"{v:.1%}" for v in fractions)
            print(f"| {row['sea_state']} | {row['hs']:g} | {row['tp']:g} | {name} | {miac} | "
                  f"{sat} | {c['n_diverged']}/{row['n']} |")  # fmt: skip
