"""The figures say what the run did: the control figure's delivered force and its
saturated fraction."""

from typing import NamedTuple

import numpy as np
import pytest

from usvjax.experiments import plots


class _History(NamedTuple):
    t: np.ndarray
    tau: np.ndarray
    tau_delivered: np.ndarray
    estimates: dict


class _Metrics(NamedTuple):
    saturated_fraction: np.ndarray


class _Result(NamedTuple):
    metrics: _Metrics
    history: _History


def _result(delivered, saturated=(0.0, 0.0, 0.0)):
    t = np.linspace(0.0, 1.0, 101)
    tau = np.stack([np.sin(5 * t) * 30, np.cos(3 * t) * 2, t - 0.5], axis=1)
    return _Result(_Metrics(np.asarray(saturated)), _History(t, tau, delivered(tau), {}))


@pytest.fixture
def drawn(monkeypatch, tmp_path):
    """The legend texts of each axis of the figure ``control_figure`` draws."""
    legends = []

    def keep(fig, path, **margins):
        legends.extend([[x.get_text() for x in ax.get_legend().get_texts()]
                        if ax.get_legend() else [] for ax in fig.axes])  # fmt: skip
        plots.plt.close(fig)
        return path

    monkeypatch.setattr(plots, "_save", keep)

    def draw(result):
        plots.control_figure(result, "C4", "SET1", tmp_path / "c.png")
        return legends

    return draw


def test_the_same_force_a_few_ulps_apart_is_one_curve(drawn):
    ulps = _result(lambda tau: np.nextafter(tau, np.inf))  # evaluated apart, as the loop does
    assert drawn(ulps) == [[], [], []]


def test_a_clipped_force_is_drawn_with_the_rollouts_saturated_fraction(drawn):
    # the label is the rollout's count over every step, not the decimated samples'
    clipped = _result(lambda tau: np.clip(tau, -20.0, 20.0), saturated=(0.375, 0.0, 0.0))
    legends = drawn(clipped)
    assert legends[0] == ["commanded", "delivered (38 % of the steps saturated)"]
    assert legends[2][1] == "delivered (0 % of the steps saturated)"


def test_a_diverged_run_has_no_saturated_fraction(drawn):
    clipped = _result(lambda tau: np.clip(tau, -20.0, 20.0), saturated=(np.nan,) * 3)
    assert drawn(clipped)[0] == ["commanded", "delivered"]


def test_differs_needs_the_same_shape():
    tau = np.ones((4, 3))
    assert not plots._differs(None, tau)
    assert not plots._differs(np.ones((4, 2)), tau)
    assert plots._differs(tau * (1 - 1e-6), tau)
