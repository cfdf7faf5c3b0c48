"""Bad input is rejected at the edge with a message naming the value; divergence is data."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(Delta=0.0), "Delta"),
        (dict(Delta=-0.1), "Delta"),
        (dict(delta=0.0), "delta"),
        (dict(delta=-1.0), "delta"),
        (dict(H=[0.1309, 0.0, 0.1309]), "H"),
        (dict(Kv=float("nan")), "Kv"),
        (dict(width=0.0), "width"),
        (dict(centres=np.zeros((5, 3))), "centres"),
    ],
)
def test_bad_smc_gains(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.smc_gains(**kwargs)


def test_bad_pid_gains():
    with pytest.raises(ValueError, match="Ki"):
        usvjax.pid_gains(Ki=float("inf"))


def test_bad_gains_passed_to_simulate_are_checked():
    g = usvjax.smc_gains()._replace(Delta=jnp.asarray(-1.0))
    with pytest.raises(ValueError, match="Delta"):
        usvjax.simulate("C4", "SET1", gains=g, t_final=0.1)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(dt=0.0), "dt"),
        (dict(dt=-1e-3), "dt"),
        (dict(dt=float("nan")), "dt"),
        (dict(mode="sampled", ts=0.0015), "multiple"),
        (dict(mode="sampled", ts=None), "sample time"),
        (dict(mode="euler"), "mode"),
        (dict(ts=0.01), "sampled"),
        (dict(t_final=-1.0), "t_final"),
        (dict(eta0=[0.0, float("nan"), 0.0]), "eta0"),
        (dict(plant=usvjax.cybership2()._replace(m=jnp.asarray(-2.0))), "mass"),
        (
            dict(dist=usvjax.disturbance()._replace(ds_scale=jnp.array([1.0, jnp.nan, 1.0]))),
            "ds_scale",
        ),
    ],
)
def test_bad_simulation_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.simulate("C4", "SET1", **({"t_final": 0.1} | kwargs))


def test_dt_too_large_for_gains_is_refused():
    # the section V gains put the fastest mode near 400 1/s: RK4 needs dt <= ~6.9e-3
    with pytest.raises(usvjax.StepSizeError, match=r"dt must be <= 0\.0068"):
        usvjax.simulate("C4", "SET1", dt=1e-2, t_final=5.0)
    # softer gains allow the same dt (the grid of test_divergence_is_flagged_not_nan: one
    # compiled program for both)
    res = usvjax.simulate(
        "C4", "SET1", dt=1e-2, t_final=5.0, gains=usvjax.smc_gains(Kv=10.0, xi=5.0)
    )
    assert not bool(res.metrics.diverged)


def test_step_bound_tracks_the_gains():
    model = usvjax.cybership2()
    b1 = usvjax.check_step_size("C4", "SET1", usvjax.smc_gains(), model, 1e-3)
    b2 = usvjax.check_step_size("C4", "SET1", usvjax.smc_gains(xi=200.0), model, 1e-3)
    assert b2 < b1
    eigs = usvjax.closed_loop_eigenvalues("C4", "SET1", usvjax.smc_gains(), model)
    # the yaw s-mode: (Kv + xi/Delta)/m33 with m33 = 2.76 plus coupling -> ~400 1/s
    assert 350 < np.max(np.abs(eigs)) < 450


def test_sampled_mode_warns_about_chatter():
    with pytest.warns(UserWarning, match="chattering"):
        usvjax.simulate("C4", "SET1", mode="sampled", ts=0.01, t_final=0.2)


def test_unknown_controller():
    with pytest.raises(ValueError, match="unknown controller"):
        usvjax.simulate("C9", "SET1")
    assert usvjax.get_controller("c1") is usvjax.LINEAR  # labels are case-insensitive


def test_divergence_is_flagged_not_nan():
    # RK4 outside its stability region (check disabled on purpose) blows up quickly. The
    # linear gain must be the culprit: an unstable sat(s) alone only chatters (it saturates).
    res = usvjax.simulate(
        "C4",
        "SET1",
        dt=1e-2,
        t_final=5.0,
        check_dt=False,
        history=True,
        gains=usvjax.smc_gains(Kv=2000.0),
    )
    m = res.metrics
    assert bool(m.diverged)
    assert 0 < float(m.t_diverged) < 5.0
    assert np.all(np.isnan(np.asarray(m.miac)))
    # the history after the event is frozen at the last good state, not NaN
    assert np.all(np.isfinite(np.asarray(res.history.eta)))


def test_unstable_gains_flag_divergence_time():
    res = usvjax.simulate(
        "C2", "SET1", gains=usvjax.pid_gains(Kp=-50.0), t_final=40.0, history=False
    )
    assert bool(res.metrics.diverged)
    assert math.isfinite(float(res.metrics.t_diverged))


def test_healthy_run_has_no_divergence_time():
    # the grid of test_unstable_gains_flag_divergence_time: one compiled program for both
    m = usvjax.simulate("C2", "SET1", t_final=40.0, history=False).metrics
    assert not bool(m.diverged) and math.isnan(float(m.t_diverged))


@pytest.mark.slow
@pytest.mark.xdist_group(
    "reproduce"
)  # its float64 half is tests/config/test_scenario.py's reproduce
@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_float32_miac_within_one_percent_of_float64(tmp_path, mode, capsys):
    """``usvjax reproduce --dtype float32`` (a fresh process, x64 off) against float64:
    C1-C4 on SET1 and SET2 within 1 % on every axis. The loop carries the tracking error,
    not the pose (usvjax/simulation/closed_loop.py); with absolute positions C3/C4 were off by up
    to 85 %."""
    import json
    import os
    import subprocess
    import sys

    from usvjax.cli import main

    args = ["reproduce", "--no-figures", "--json", "--mode", mode]
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    proc = subprocess.run(
        [sys.executable, "-m", "usvjax", *args, "--dtype", "float32", "--out", str(tmp_path / "a")],
        capture_output=True, text=True, env=env, check=True,
    )  # fmt: skip
    assert json.loads((tmp_path / "a" / "config.json").read_text())["dtype"] == "float32"
    assert main([*args, "--out", str(tmp_path / "b")]) == 0
    f64, f32 = json.loads(capsys.readouterr().out), json.loads(proc.stdout)
    for traj in ("SET1", "SET2"):
        assert set(f32[traj]) == {"C1", "C2", "C3", "C4"}
        for c, axes in f64[traj].items():
            for axis, ref in axes.items():
                assert f32[traj][c][axis] == pytest.approx(ref, rel=1e-2), (traj, c, axis)


def test_a_configuration_holds_the_mode_object_and_records_its_keys():
    """SweepConfig, TuningSetup and ReproduceConfig take the mode object (no ``ts`` of
    their own beside it), and their records keep the ``mode``/``ts`` keys that a resumed
    run is compared on."""
    from tuning.loss import TuningSetup
    from usvjax.experiments.reproduce import ReproduceConfig
    from usvjax.experiments.sweep import SweepConfig
    from usvjax.simulation.modes import mode_record

    sampled = usvjax.Sampled(0.02)
    for cls in (SweepConfig, TuningSetup, ReproduceConfig):
        with pytest.raises(TypeError, match="ts"):
            cls(mode="sampled", ts=0.02)
        with pytest.raises(ValueError, match=r"Sampled\(ts\)"):
            cls(mode="sampled", t_final=1.0).validate()
    tune = TuningSetup(mode=sampled, dt=2e-3, t_final=1.0).validate()
    assert tune.mode == sampled and tune.to_dict()["mode"] == "sampled"
    assert tune.to_dict()["ts"] == 0.02
    sweep = SweepConfig(controllers=("C2",), n=2, mode="continuous", dt=2e-3, t_final=1.0)
    sweep = sweep.validate()
    assert sweep.mode == usvjax.Continuous()
    assert {k: sweep.to_dict()[k] for k in ("mode", "ts")} == {"mode": "continuous", "ts": None}
    repro = ReproduceConfig(mode=sampled, t_final=1.0, controllers=("C2",)).validate()
    assert repro.to_dict()["mode"] == "sampled" and repro.to_dict()["ts"] == 0.02
    assert mode_record(usvjax.Sampled(0.01, 3)) == {"mode": "sampled", "ts": 0.01, "delay": 3}


def test_a_mode_given_as_its_name_beside_a_file_that_sets_the_same_is_no_conflict():
    from usvjax.config.scenario import apply_file
    from usvjax.experiments.sweep import SweepConfig

    file = {"trajectory": {"kind": "SET1"}, "simulation": {"mode": "continuous", "dt": 0.002}}
    cfg = apply_file(SweepConfig(mode="continuous", file=file), ("mode", "dt"))
    assert cfg.mode == usvjax.Continuous() and cfg.dt == 0.002
    with pytest.raises(ValueError, match="conflicts with the scenario file"):
        apply_file(SweepConfig(mode=usvjax.Sampled(0.01), file=file), ("mode",))
