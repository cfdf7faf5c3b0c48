"""Figures of a robustness sweep: distributions, ECDFs, influence scatter, sensitivity bars,
and with sea states MIAC and time in saturation per sea state."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usvjax.controllers import controller_color
from usvjax.experiments.runfiles import save_figure
from usvjax.experiments.sweep_summary import sampled_factors
from usvjax.simulation.metrics import AXES  # noqa: E402


def _finite(v):
    return v[np.isfinite(v) & (v > 0)]


def sweep_figures(cfg, results: dict, summary: dict, out: Path) -> list[Path]:
    out = Path(out)
    names = list(cfg.controllers)
    factors = sampled_factors(cfg, results)
    paths = []

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for j, (ax, a) in enumerate(zip(axes, AXES, strict=True)):
        data = [_finite(results[f"{n}.miac"][:, j]) for n in names]
        ax.boxplot(data, tick_labels=names, showfliers=True, flierprops={"markersize": 2})
        ax.set_yscale("log")
        ax.set_title(f"MIAC {a}_e over {cfg.n} vessels")
        ax.grid(alpha=0.3, which="both")
    fig.suptitle(f"{cfg.trajectory}, variation {cfg.variation.relative:g}")
    fig.tight_layout()
    paths.append(out / "miac_distributions.png")
    save_figure(fig, paths[-1])
    plt.close(fig)

    fig, axes = plt.subplots(1, 3, figsize=(13, 4))
    for j, (ax, a) in enumerate(zip(axes, AXES, strict=True)):
        for n in names:
            v = np.sort(_finite(results[f"{n}.miac"][:, j]))
            if v.size:
                ax.step(
                    v,
                    np.arange(1, v.size + 1) / v.size,
                    where="post",
                    color=controller_color(n),
                    label=n,
                )
        ax.set_xscale("log")
        ax.set(title=f"ECDF of MIAC {a}_e", xlabel="MIAC", ylabel="fraction of vessels")
        ax.grid(alpha=0.3, which="both")
    axes[0].legend()
    fig.tight_layout()
    paths.append(out / "miac_ecdf.png")
    save_figure(fig, paths[-1])
    plt.close(fig)

    fig, axes = plt.subplots(len(names), 3, figsize=(13, 3.2 * len(names)), squeeze=False)
    for i, n in enumerate(names):
        for j, a in enumerate(AXES):
            ax = axes[i, j]
            info = summary["controllers"][n][a].get("most_influential")
            if not info:
                ax.set_visible(False)
                continue
            p = info["parameter"]
            x = factors[p]
            ax.scatter(x, results[f"{n}.miac"][:, j], s=3, alpha=0.4, color=controller_color(n))
            ax.set_yscale("log")
            ax.set(xlabel=p, ylabel=f"{n} MIAC {a}", title=f"Spearman {info['spearman']:+.2f}")
            ax.grid(alpha=0.3)
    fig.tight_layout()
    paths.append(out / "miac_vs_influential.png")
    save_figure(fig, paths[-1])
    plt.close(fig)

    if "sensitivity" in summary:
        fig, axes = plt.subplots(len(names), 3, figsize=(15, 3.5 * len(names)), squeeze=False)
        for i, n in enumerate(names):
            for j, a in enumerate(AXES):
                el = summary["sensitivity"][n][a]["elasticity"]
                items = sorted(
                    ((k, v) for k, v in el.items() if v != 0), key=lambda kv: -abs(kv[1])
                )[:12]
                ax = axes[i, j]
                ax.barh(
                    [k for k, _ in items][::-1],
                    [v for _, v in items][::-1],
                    color=controller_color(n),
                )
                ax.set_title(f"{n} {a}: d log MIAC / d log theta")
                ax.grid(alpha=0.3, axis="x")
        fig.tight_layout()
        paths.append(out / "sensitivity.png")
        save_figure(fig, paths[-1])
        plt.close(fig)
    if summary.get("sea_states"):
        paths.append(_sea_state_figure(summary["sea_states"], names, out / "sea_states.png"))
    return paths


def _sea_state_figure(rows: list, names: list, path: Path) -> Path:
    """Mean MIAC per axis (log) and mean time in saturation per axis against the sea state."""
    labels = [f"{r['hs']:g} m / {r['tp']:g} s" for r in rows]
    x = np.arange(len(rows))
    fig, axes = plt.subplots(2, 3, figsize=(14, 7), sharex=True)
    for j, a in enumerate(AXES):
        for k, (key, ax) in enumerate((("miac_mean", axes[0, j]),
                                       ("saturated_fraction_mean", axes[1, j]))):  # fmt: skip
            for n in names:
                y = [r["controllers"][n][key][j] for r in rows]
                y = np.array([np.nan if v is None else v for v in y], dtype=float)
                ax.plot(x, y, "o-", color=controller_color(n), label=n)
            if k == 0:
                ax.set_yscale("log")
                ax.set_title(f"mean MIAC {a}_e")
            else:
                ax.set_title(f"time in saturation, {('X', 'Y', 'N')[j]}")
                ax.set_xticks(x, labels, rotation=30)
                ax.set_xlabel("sea state (Hs / Tp)")
            ax.grid(alpha=0.3, which="both")
    axes[0, 0].legend()
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)
    return path
