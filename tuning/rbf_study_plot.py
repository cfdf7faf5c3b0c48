"""The study's figure: C4/C3 MIAC per condition and axis (:mod:`tuning.rbf_study`)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

__all__ = ["ratio_figure"]


def ratio_figure(study: dict, path=None):
    """Bars of the mean C4/C3 ratio with the held-out spread, one panel per axis.

    Args:
        study: :func:`tuning.rbf_study.run_study`'s result.
        path: where to save the PNG; None returns the figure unsaved.
    """
    conditions = study["conditions"]
    names = list(conditions[0]["ratios"])
    labels = [f"{c['trajectory']}\n{c['condition']}\n{c['mode']}" for c in conditions]
    fig, axes = plt.subplots(3, 1, figsize=(max(6.0, 1.4 * len(labels) + 3), 9), sharex=True)
    width = 0.8 / len(names)
    x = np.arange(len(conditions))
    for a, (ax, axis) in enumerate(zip(axes, ("x", "y", "psi"), strict=True)):
        for k, name in enumerate(names):
            mean = [c["ratios"][name]["mean"][a] for c in conditions]
            std = [c["ratios"][name]["std"][a] for c in conditions]
            mean = np.array([np.nan if m is None else m for m in mean])
            std = np.array([np.nan if s is None else s for s in std])
            ax.bar(x + (k - (len(names) - 1) / 2) * width, mean, width, yerr=std, label=name,
                   capsize=2)  # fmt: skip
        ax.axhline(1.0, color="k", lw=0.8)
        ax.set_ylabel(f"C4/C3 MIAC, {axis}")
        ax.set_yscale("log")
    axes[-1].set_xticks(x, labels, fontsize=8)
    axes[0].legend(fontsize=7, ncol=2)
    axes[0].set_title("C4 over C3 on held-out vessels (mean, bar: std over vessels)")
    fig.tight_layout()
    if path is not None:
        fig.savefig(path, dpi=110)
        plt.close(fig)
    return fig
