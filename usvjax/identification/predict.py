"""Free-run prediction of logged runs in windows: how well a vessel predicts data.

A window of ``S`` seconds starts every ``S / 3`` seconds of each run, from the measured
state, and is driven by the measured inputs (:func:`~usvjax.identification.open_loop.
replay`). Per window and signal ``s`` of ``(u, v, r)``::

    NRMSE_s = sqrt(mean_k (s_pred[k] - s_meas[k])^2) / std(s over the whole run)

(``k`` the window's samples after its first), averaged over the windows; and the
position error at the window's end, ``|(x, y)_pred - (x, y)_meas|``, whose median and 90th
percentile are reported. A window whose prediction is not finite (a model driven outside
its range) is counted as diverged and left out of the averages. The windows of all runs
go through one ``vmap``: one compiled program per vessel type, window length and count.
"""

from __future__ import annotations

import functools
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.identification.inputs import InputModel
from usvjax.identification.open_loop import replay

__all__ = ["Prediction", "predict_windows", "summarise"]


class Prediction(NamedTuple):
    """The windows' predictions and errors.

    Attributes:
        run: ``(B,)`` the index of each window's run in the logs given.
        t0: ``(B,)`` each window's start [s].
        nrmse: ``(B, 3)`` per window, u, v, r.
        position_error: ``(B,)`` [m] at each window's end.
        eta, nu: ``(B, W, 3)`` the predicted states.
        finite: ``(B,)`` the windows whose prediction is finite.
    """

    run: np.ndarray
    t0: np.ndarray
    nrmse: np.ndarray
    position_error: np.ndarray
    eta: np.ndarray
    nu: np.ndarray
    finite: np.ndarray


def _starts(n: int, length: int, every: int) -> range:
    return range(0, n - length + 1, every)


def predict_windows(vessel, model: InputModel, logs, seconds: float, *, substeps: int = 10,
                    hold: str = "zoh", coefficients=None) -> Prediction:  # fmt: skip
    """Predict every window of ``seconds`` of ``logs`` (module docstring).

    Args:
        vessel: the vessel (any the replay takes).
        model: the logs' input model.
        logs: the runs, one sample interval.
        seconds: the window's length [s]; windows start every third of it.
        substeps: RK4 steps per sample.
        hold: ``"zoh"`` or ``"linear"``.
        coefficients: the input model's coefficients (None: its defaults).

    Raises:
        ValueError: a window under two samples, or no run as long as one window.
    """
    logs = list(logs)
    step = logs[0].step
    length = round(seconds / step) + 1
    every = max(1, round(seconds / 3 / step))
    if length < 2:
        raise ValueError(f"--window {seconds:g} s is under one sample ({step:g} s)")
    idx = [(i, s) for i, g in enumerate(logs) for s in _starts(len(g.t), length, every)]
    if not idx:
        longest = max(g.t[-1] - g.t[0] for g in logs)
        raise ValueError(f"--window {seconds:g} s is longer than every run (the longest "
                         f"{longest:.1f} s)")  # fmt: skip
    windows = [logs[i].window(s, length) for i, s in idx]
    ins = jnp.asarray(np.stack([w.inputs for w in windows]))
    eta0 = jnp.asarray(np.stack([w.eta[0] for w in windows]))
    nu0 = jnp.asarray(np.stack([w.nu[0] for w in windows]))
    c = model.coefficients if coefficients is None else coefficients
    run = _replay_program(model.structure(), int(substeps), hold)
    eta, nu = (np.asarray(a) for a in run(vessel, c, jnp.asarray(step, dtype=float), ins,
                                          eta0, nu0))  # fmt: skip
    meas_nu = np.stack([w.nu for w in windows])
    meas_eta = np.stack([w.eta for w in windows])
    std = np.stack([np.std(logs[i].nu, axis=0) for i, _ in idx])
    std = np.where(std > 0, std, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        rmse = np.sqrt(np.mean((nu[:, 1:] - meas_nu[:, 1:]) ** 2, axis=1))
        pos = np.hypot(*(eta[:, -1, :2] - meas_eta[:, -1, :2]).T)
    finite = np.isfinite(eta).all(axis=(1, 2)) & np.isfinite(nu).all(axis=(1, 2))
    t0 = np.array([logs[i].t[s] for i, s in idx])
    return Prediction(np.array([i for i, _ in idx]), t0, rmse / std, pos, eta, nu, finite)


@functools.lru_cache(maxsize=16)
def _replay_program(model: InputModel, substeps: int, hold: str):
    """The windows' replay, one program per input model, substeps and hold: the vessel,
    the input model's coefficients, the sample interval and the windows are its
    arguments, so that predicting with another fit's vessel compiles nothing."""

    def one(vessel, c, step, u, e, n):
        return replay(vessel, model, u, e, n, step, substeps, hold, c)

    return jax.jit(jax.vmap(one, in_axes=(None, None, None, 0, 0, 0)))


def summarise(p: Prediction) -> dict:
    """``{"windows", "diverged", "nrmse": {u, v, r}, "position_error_m": {median, p90}}``
    over the finite windows (None where none is)."""
    ok = p.finite
    if ok.any():
        nrmse = {k: float(np.mean(p.nrmse[ok, j])) for j, k in enumerate("uvr")}
        pos = {"median": float(np.median(p.position_error[ok])),
               "p90": float(np.percentile(p.position_error[ok], 90))}  # fmt: skip
    else:
        nrmse = dict.fromkeys("uvr")
        pos = {"median": None, "p90": None}
    return {"windows": int(len(ok)), "diverged": int((~ok).sum()), "nrmse": nrmse,
            "position_error_m": pos}  # fmt: skip
