"""Path following composes with every element of the tracking loop: the sea and its
drift, the wind, the Gauss-Markov current, the thrusters' lag and limits, the sensors'
noise; and a value edited in any of them compiles nothing."""

import tomllib

import jax
import numpy as np
import pytest

from tests.missions import otter_mission
from usvjax.config.scenario import parse_scenario
from usvjax.experiments.path_run import run_path_following

_EVENTS: list[str] = []
jax.monitoring.register_event_duration_secs_listener(
    lambda event, duration, **kw: _EVENTS.append(kw.get("fun_name", "?"))
    if event == "/jax/core/compile/backend_compile_duration" else None
)  # fmt: skip

MAX_TAU = (150.0, 150.0, 40.0)


def _at_sea(hs=0.3, wind=5.0, eta_std=0.01):
    base = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 15.0]], 20.0, current_deg=90.0)
    base = base.replace("direction_deg = 90.0\n", "direction_deg = 90.0\nsigma = 0.05\n"
                        "time_constant = 20.0\n")  # fmt: skip
    return (
        base
        + f"""
[environment.waves]
hs = {hs}
tp = 3.0
direction_deg = 90.0
seed = 1

[environment.wave_drift]
draft = 0.195

[environment.wind]
speed = {wind}
direction_deg = 45.0

[actuators]
max_tau = {list(MAX_TAU)}
time_constant = 0.2

[sensors]
eta_std = {eta_std}
eta_dot_std = 0.01
seed = 2
"""
    )


def _run(text):
    return run_path_following(parse_scenario(tomllib.loads(text)), quiet=True)


@pytest.fixture(scope="module")
def runs():
    calm = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 15.0]], 20.0, current_deg=90.0)
    return _run(calm), _run(_at_sea())


def test_every_element_acts_on_the_path_and_the_run_stays_on_it(runs):
    (calm, _), (sea, hist) = runs
    for kind in ("los", "ilos"):
        assert not sea[kind]["diverged"]
        assert sea[kind]["mean_abs_cross_track"] != calm[kind]["mean_abs_cross_track"]
        assert sea[kind]["mean_abs_cross_track"] < 5.0
        tau = np.abs(np.asarray(hist[kind][3]))
        # the delivered force: inside the limits, no sway force from the autopilot
        assert np.all(tau <= np.asarray(MAX_TAU) * (1 + 1e-12))
        assert np.all(tau[:, 1] == 0.0)


def test_the_thrusters_lag_the_autopilot(runs):
    _, (_, hist) = runs
    tau = np.asarray(hist["ilos"][3])
    # first-order thrusters with T = 0.2 s: no step in the delivered force between
    # grid points larger than dt / T of the limit's span
    assert np.max(np.abs(np.diff(tau[:, 0]))) < 0.05 / 0.2 * 2 * MAX_TAU[0]


@pytest.mark.parametrize(
    "edit", [{"hs": 0.2}, {"wind": 7.0}, {"eta_std": 0.02}], ids=["hs", "wind", "noise"]
)
def test_editing_an_element_value_compiles_nothing(runs, edit):
    before = len(_EVENTS)
    entries, _ = _run(_at_sea(**edit))
    assert [e for e in _EVENTS[before:] if "_follow" in e] == []
    assert entries["ilos"]["mean_abs_cross_track"] != runs[1][0]["ilos"]["mean_abs_cross_track"]


def test_the_compilation_log_sees_path_following_programs(runs):
    # the test above counts these; were the name not in the log it could not fail
    assert any("_follow" in e for e in _EVENTS)


def _sampled(ts, delay=0.0):
    text = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 15.0]], 20.0, current_deg=90.0)
    text = text.replace("dt = 0.05\n", f"dt = 0.05\nmode = 'sampled'\nts = {ts}\n")
    return _run(text + (f"\n[sensors]\ndelay = {delay}\n" if delay else ""))[0]


def test_a_sampled_autopilot_at_the_step_rate_is_the_continuous_one(runs):
    (calm, _), _ = runs
    held = _sampled(0.05)
    for kind in ("los", "ilos"):
        # a zero-order hold over one step and Euler integral states: O(dt) apart
        assert held[kind]["mean_abs_cross_track"] == pytest.approx(
            calm[kind]["mean_abs_cross_track"], rel=0.05
        )  # fmt: skip
        assert held[kind]["mean_abs_cross_track"] != calm[kind]["mean_abs_cross_track"]


def test_a_measurement_delay_near_the_heading_loops_time_scale_degrades_the_path():
    # wn = 1 rad/s: a 2 s old measurement leaves the heading loop badly lagged (at 0.5 s
    # the mean moves by 0.1 %, either way: no test there)
    prompt, late = _sampled(0.1), _sampled(0.1, delay=2.0)
    for kind in ("los", "ilos"):
        assert late[kind]["mean_abs_cross_track"] > 1.2 * prompt[kind]["mean_abs_cross_track"]
        assert late[kind]["max_abs_cross_track"] > 2 * prompt[kind]["max_abs_cross_track"]
        assert not late[kind]["diverged"]


def test_editing_a_guidance_setting_compiles_nothing(runs):
    calm = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 15.0]], 20.0, current_deg=90.0)
    before = len(_EVENTS)
    edited, _ = _run(calm.replace("lookahead = 5.0", "lookahead = 4.0").replace(
        "kappa = 0.5", "kappa = 0.3"))  # fmt: skip
    assert [e for e in _EVENTS[before:] if "_follow" in e] == []
    assert edited["ilos"]["mean_abs_cross_track"] != runs[0][0]["ilos"]["mean_abs_cross_track"]
