"""Figures of section V (Figs 4-11) from rollout histories. Matplotlib, Agg backend."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from usvjax.controllers import controller_color
from usvjax.experiments.runfiles import save_figure
from usvjax.guidance.laws import get_guidance_law

__all__ = [
    "paper_figures", "trajectory_figures", "tracking_figure", "control_figure", "estimate_figure",
]  # fmt: skip

_AXIS_LABELS = ("x_e [m]", "y_e [m]", "psi_e [rad]")


def _save(fig, path: Path, **margins) -> Path:
    """Place the axes at fixed margins (fractions of the figure), write and close.

    Fixed margins, not ``tight_layout``: measuring every tick label's extent to place
    the axes took a sixth to a third of the figures' time (``benchmarks/figures.py``,
    docs/performance.md). The margins leave room for the widest labels these figures
    draw.
    """
    fig.subplots_adjust(**margins)
    save_figure(fig, path)
    plt.close(fig)
    return path


def _decimate(hist, max_points: int = 4000):
    n = np.asarray(hist.t).shape[0]
    stride = max(1, n // max_points)
    out = {k: np.asarray(v)[::stride] for k, v in hist._asdict().items()
           if k != "estimates" and v is not None}  # fmt: skip
    estimates = hist.estimates if isinstance(hist.estimates, dict) else {}
    out["estimates"] = {k: np.asarray(v)[::stride] for k, v in estimates.items()}
    return out


def tracking_figure(per_ctrl: dict, trajectory: str, path: Path, waypoints=None) -> Path:
    """Figs 4/8: (a) path in the plane, (b) |tracking errors| over time, per controller.

    Args:
        per_ctrl: ``{controller: SimulationResult}`` with histories.
        trajectory: the trajectory's name, for the titles.
        path: the PNG to write.
        waypoints: ``(n, 2)`` waypoints to mark in the plane, or None.
    """
    fig = plt.figure(figsize=(12, 7))
    ax_path = fig.add_subplot(1, 2, 1)
    err_axes = [fig.add_subplot(3, 2, 2 * i + 2) for i in range(3)]
    ref_drawn = False
    for name, res in per_ctrl.items():
        h = _decimate(res.history)
        if not ref_drawn:
            ax_path.plot(h["eta_d"][:, 0], h["eta_d"][:, 1], "k--", lw=1.5, label="reference")
            ref_drawn = True
        ax_path.plot(h["eta"][:, 0], h["eta"][:, 1], color=controller_color(name), lw=1, label=name)
        for j, ax in enumerate(err_axes):
            ax.semilogy(
                h["t"],
                np.maximum(np.abs(h["e"][:, j]), 1e-9),
                color=controller_color(name),
                lw=0.8,
                label=name,
            )
    if waypoints is not None:
        wp = np.asarray(waypoints, dtype=float)
        ax_path.plot(wp[:, 0], wp[:, 1], "ks", ms=6, mfc="none", label="waypoints")
    ax_path.set(xlabel="x [m]", ylabel="y [m]", title=f"{trajectory}: path (a)", aspect="equal")
    ax_path.legend()
    for j, ax in enumerate(err_axes):
        ax.set_ylabel("|" + _AXIS_LABELS[j].split(" ")[0] + "|")
        ax.grid(True, which="major", alpha=0.3)
    err_axes[0].set_title(f"{trajectory}: tracking errors (b), log scale")
    err_axes[0].legend(ncol=4, fontsize=8)
    err_axes[-1].set_xlabel("t [s]")
    return _save(fig, path, left=0.06, right=0.98, bottom=0.08, top=0.95, wspace=0.2, hspace=0.25)


def _differs(delivered, commanded) -> bool:
    """Whether the delivered force differs from the command by more than rounding: with
    no element in the way the two are the same force, evaluated apart, and a few ulps
    apart."""
    if delivered is None or delivered.shape != commanded.shape:
        return False
    scale = np.max(np.abs(commanded), axis=0, initial=0.0)
    return bool(np.any(np.abs(delivered - commanded) > 1e-9 * scale))


def control_figure(res, name: str, trajectory: str, path: Path) -> Path:
    """Figs 5/9: control inputs tau (body frame); where actuators deliver another force
    (limits, thruster dynamics), the commanded and the delivered tau, and the fraction of
    the steps whose command the actuators could not deliver (the rollout's own count,
    ``Metrics.saturated_fraction``)."""
    h = _decimate(res.history)
    delivered = h.get("tau_delivered")
    both = _differs(delivered, h["tau"])
    saturated = np.asarray(res.metrics.saturated_fraction, dtype=float).reshape(-1)
    fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    for j, (ax, lab) in enumerate(
        zip(axes, ("tau_x [N]", "tau_y [N]", "tau_n [N m]"), strict=True)
    ):
        ax.plot(h["t"], h["tau"][:, j], lw=0.8, label="commanded" if both else None)
        if both:
            label = "delivered"  # a diverged run has no fraction (NaN)
            if np.isfinite(saturated[j]):
                label += f" ({100 * saturated[j]:.0f} % of the steps saturated)"
            ax.plot(h["t"], delivered[:, j], lw=0.8, color="tab:red", label=label)
            ax.legend(fontsize=8)
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
    axes[0].set_title(f"{trajectory}: control input of {name}")
    axes[-1].set_xlabel("t [s]")
    return _save(fig, path, left=0.12, right=0.97, bottom=0.08, top=0.95, hspace=0.12)


#: How the figures name the paper's estimates; any other is drawn under its own name.
_ESTIMATE_LABELS = {
    "d_s_hat": ("disturbance observer", "observer d_s_hat (31)", "true d_s (47)"),
    "d_m_hat": ("RBFNN approximation", "RBFNN d_m_hat (24)", "true d_m (44)-(46)"),
}


def estimate_figure(res, name: str, trajectory: str, path: Path, estimate: str) -> Path:
    """Figs 6/10 (``estimate="d_s_hat"``) and 7/11 (``"d_m_hat"``): estimate against truth.

    An estimate named ``"<d>_hat"`` is drawn against the history's true ``<d>``. The
    observer (31) estimates the lumped d_s + d_m (see (35)), so its figure shows both
    the true d_s and d_s + d_m.
    """
    h = _decimate(res.history)
    truth_name = estimate.removesuffix("_hat")
    title, label_est, label_true = _ESTIMATE_LABELS.get(
        estimate, (estimate, estimate, f"true {truth_name}")
    )
    fig, axes = plt.subplots(3, 2, figsize=(12, 7), sharex=True)
    for j in range(3):
        ax, ax_err = axes[j, 0], axes[j, 1]
        est, true = h["estimates"][estimate][:, j], h[truth_name][:, j]
        if estimate == "d_s_hat":
            lumped = true + h["d_m"][:, j]
            ax.plot(h["t"], lumped, color="tab:gray", lw=0.8, label="true d_s + d_m")
        ax.plot(h["t"], true, color="tab:red", lw=1, label=label_true)
        ax.plot(h["t"], est, color="tab:blue", lw=1, label=label_est)
        ax_err.plot(h["t"], true - est, color="k", lw=0.8)
        ax.set_ylabel(("x", "y", "psi")[j])
        ax.grid(alpha=0.3)
        ax_err.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title(f"{trajectory}, {name}: {title}")
    axes[0, 1].set_title("truth - estimate")
    for ax in axes[-1]:
        ax.set_xlabel("t [s]")
    return _save(fig, path, left=0.07, right=0.98, bottom=0.08, top=0.95, wspace=0.2, hspace=0.12)


#: File-name stems of the paper's estimate figures.
_ESTIMATE_FILES = {"d_s_hat": "observer", "d_m_hat": "rbfnn"}


def trajectory_figures(trajectory: str, per_ctrl: dict, out: Path) -> list[Path]:
    """Write one trajectory's figures of section V that the controllers run allow: the
    tracking figure of every controller, C4's (or the first controller's) control input
    and the estimates it keeps.

    Args:
        trajectory: the trajectory's name (``"SET1"``), for the titles and file names.
        per_ctrl: ``{controller: SimulationResult with history}``.
        out: the folder.

    Returns:
        The paths written.
    """
    out = Path(out)
    paths = [tracking_figure(per_ctrl, trajectory, out / f"{trajectory}_tracking.png")]
    focus = "C4" if "C4" in per_ctrl else next(iter(per_ctrl))
    res = per_ctrl[focus]
    paths.append(control_figure(res, focus, trajectory, out / f"{trajectory}_control_{focus}.png"))
    estimates = res.history.estimates if isinstance(res.history.estimates, dict) else {}
    for est in estimates:
        if est.endswith("_hat") and est.removesuffix("_hat") in res.history._fields:
            stem = _ESTIMATE_FILES.get(est, est)
            path = out / f"{trajectory}_{stem}_{focus}.png"
            paths.append(estimate_figure(res, focus, trajectory, path, est))
    return paths


def paper_figures(results: dict, out: Path) -> list[Path]:
    """Write every figure of section V that the controllers run allow
    (:func:`trajectory_figures` of each trajectory).

    Args:
        results: ``{trajectory: {controller: SimulationResult with history}}``.
        out: the folder.

    Returns:
        The paths written.
    """
    return [p for tr, per_ctrl in results.items() for p in trajectory_figures(tr, per_ctrl, out)]


def path_following_figures(histories: dict, waypoints, name: str, folder: Path) -> list[Path]:
    """Path following: the tracks in the plane with the legs and waypoints
    (``path.png``), and the cross-track error of each guidance law (``cross_track.png``).

    Args:
        histories: ``{kind: (t, eta, cross, tau)}``
            (:func:`usvjax.guidance.path_following.follow_path`).
        waypoints: the ``(n, 2)`` waypoints.
        name: the mission's name, for the titles.
        folder: where to write.
    """
    wp = np.asarray(waypoints, dtype=float)
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.plot(wp[:, 0], wp[:, 1], "k--", lw=1, label="legs")
    ax.plot(wp[:, 0], wp[:, 1], "ks", ms=6, mfc="none", label="waypoints")
    for kind, (_, eta, _, _) in histories.items():
        eta = np.asarray(eta)[:: max(1, len(eta) // 4000)]
        law = get_guidance_law(kind)
        ax.plot(eta[:, 0], eta[:, 1], color=law.color, lw=1, label=law.label or kind)
    ax.set(xlabel="x [m]", ylabel="y [m]", title=f"{name}: path following", aspect="equal")
    ax.legend()
    paths = [_save(fig, folder / "path.png", left=0.13, right=0.97, bottom=0.1, top=0.94)]
    fig, ax = plt.subplots(figsize=(8, 3.5))
    for kind, (t, _, cross, _) in histories.items():
        law = get_guidance_law(kind)
        ax.plot(np.asarray(t), np.asarray(cross), color=law.color, lw=1,
                label=law.label or kind)  # fmt: skip
    ax.axhline(0.0, color="k", lw=0.5)
    ax.set(xlabel="t [s]", ylabel="cross-track error y_e [m]", title=f"{name}: cross-track error")
    ax.grid(True, alpha=0.3)
    ax.legend()
    paths.append(_save(fig, folder / "cross_track.png", left=0.1, right=0.97, bottom=0.15, top=0.9))
    return paths
