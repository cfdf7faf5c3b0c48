"""Every edge honest: a scenario file runs no code, every setting is honoured or refused,
every number is bounded by what the run can mean, nothing is written before the last
check, nothing is adopted without its configuration, and the wave force has the sign of
linear theory. One test (or one parametrised case) per class of defect."""

import json
import math
import re
import sys

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tests.missions import otter_mission
from usvjax.cli import main
from usvjax.config.gains import load_gain_overrides, validate_gain_overrides
from usvjax.config.scenario import apply_file, load_scenario, setting_of
from usvjax.config.trajectory import _ALLOWED_IMPORTS
from usvjax.elements.sea_variation import SeaVariation
from usvjax.elements.waves import G, wave_components, wave_elevation, wave_force
from usvjax.simulation.modes import Sampled, check_grid

SHORT = "[simulation]\ndt = 0.002\nt_final = 0.2\n[controllers]\nlist = ['C2']\n"


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def _refused(capsys, argv, match, before=0):
    """``main(argv)`` exits 2 with one line matching ``match`` and no traceback (after
    ``before`` lines that a module printed on import, to stderr)."""
    assert main(argv) == 2
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    err = lines[-1]
    assert len(lines) == before + 1 and "Traceback" not in captured.err, captured.err
    assert re.search(match, err), err
    assert captured.out == ""
    return err


# ------------------------------------------------------------------ a file runs no code


@pytest.fixture
def plugin_module(tmp_path, monkeypatch):
    """A module that leaves a mark when imported, prints on import, and offers a
    trajectory, a function returning one, and callables that are not trajectories."""
    mark = tmp_path / "imported"
    (tmp_path / "edge_plugin.py").write_text(
        "import pathlib, usvjax\n"
        f"pathlib.Path({str(mark)!r}).write_text('yes')\n"
        "print('printed on import')\n"
        "TRAJ = usvjax.SET1\n"
        "def make():\n    print('printed by make')\n    return usvjax.SET2\n"
        "def needs(x):\n    return usvjax.SET2\n"
        "def not_a_trajectory():\n    return 42\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, "edge_plugin", raising=False)
    for spec in list(_ALLOWED_IMPORTS):
        if spec.startswith("edge_plugin"):
            _ALLOWED_IMPORTS.discard(spec)
    return mark


@pytest.mark.parametrize("spec", ["edge_plugin:TRAJ", "sys:exit", "tempfile:mkdtemp", "this:s"])
def test_a_scenario_file_alone_imports_nothing(tmp_path, capsys, plugin_module, spec):
    modules = set(sys.modules)
    text = SHORT + f"[trajectory]\nkind = 'function'\nfunction = '{spec}'\n"
    out = tmp_path / "out"
    _refused(capsys, ["run", str(_write(tmp_path, text)), "--out", str(out), "--json"],
             "does not run code.*--allow-import")  # fmt: skip
    assert not plugin_module.exists() and not out.exists()
    assert "this" in modules or "this" not in sys.modules  # not imported by the refusal


@pytest.mark.parametrize(
    "spec, match",
    [
        ("sys:exit", "a function of no arguments"),  # a builtin is never called
        ("edge_plugin:needs", "a function of no arguments"),
        ("edge_plugin:not_a_trajectory", "must return a usvjax.Trajectory"),
    ],
)
def test_an_allowed_import_calls_only_a_trajectory_function(tmp_path, capsys, plugin_module,
                                                             spec, match):  # fmt: skip
    text = SHORT + f"[trajectory]\nkind = 'function'\nfunction = '{spec}'\n"
    path = _write(tmp_path, text)
    argv = ["run", str(path), "--allow-import", "--out", str(tmp_path / "o")]
    _refused(capsys, argv, match, before=0 if spec.startswith("sys") else 1)
    assert not (tmp_path / "o").exists()


def test_an_allowed_import_keeps_stdout_clean(tmp_path, capsys, plugin_module):
    for attr, name in (("TRAJ", "SET1"), ("make", "SET2")):
        text = SHORT + f"[trajectory]\nkind = 'function'\nfunction = 'edge_plugin:{attr}'\n"
        sc = load_scenario(_write(tmp_path, text), allow_import=True)
        assert sc.trajectory.name == name
    captured = capsys.readouterr()
    assert captured.out == "" and "printed on import" in captured.err
    assert "printed by make" in captured.err and plugin_module.exists()


# ------------------------------------------- every setting honoured or refused: gains


@pytest.mark.parametrize(
    "argv",
    [
        ["reproduce", "--controllers", "C2", "--gains", '{"C4": {"Kv": 50}}', "--no-figures"],
        ["tune", "--controller", "C2", "--gains", '{"C4": {"Kv": 50}}', "--iters", "1"],
        ["sweep", "--controllers", "C2", "--gains", '{"C4": {"Kv": 50}}', "--n", "2"],
    ],
)
def test_gains_of_a_controller_not_run_are_refused(tmp_path, capsys, argv):
    out = tmp_path / "out"
    _refused(capsys, [*argv, "--out", str(out)], r"gains of \['C4'\].*does not run")
    assert not out.exists()


def test_tune_refuses_a_scenarios_gains_of_another_controller(tmp_path, capsys):
    path = _write(tmp_path, "[controllers]\nlist = ['C2', 'C4']\n[gains.C2]\nKp = 120.0\n")
    out = tmp_path / "out"
    _refused(capsys, ["tune", "--scenario", str(path), "--controller", "C4", "--out", str(out)],
             r"scenario's \[gains\] set gains of \['C2'\]")  # fmt: skip
    assert not out.exists()


def test_integer_gains_stay_integers():
    assert validate_gain_overrides({"C4": {"n_nodes": 3}})["C4"]["n_nodes"] == 3
    assert load_gain_overrides('{"C4": {"n_nodes": 3}}')["C4"]["n_nodes"] == 3
    with pytest.raises(ValueError, match="n_nodes must be an integer, got 3.5"):
        validate_gain_overrides({"C4": {"n_nodes": 3.5}})
    with pytest.raises(ValueError, match="must be a number"):
        validate_gain_overrides({"C4": {"n_nodes": True}})


# ------------------------------------ every setting honoured or refused: flags and files


def test_a_flag_the_file_leaves_out_is_the_flags(tmp_path):
    file = {"simulation": {"dt": 0.002}}  # no [trajectory]
    assert setting_of("SET2", "cybership2", file).trajectory.name == "SET2"
    assert setting_of("SET2", "cybership2", file).eta0 == usvjax.SET2.eta0
    # the file's key wins over a flag left at its default; a file without it, the flag's
    from tuning.loss import TuningSetup

    cfg = apply_file(TuningSetup(trajectory="SET2", file=file), ("trajectory", "dt", "mode"))
    assert cfg.trajectory == "SET2" and cfg.dt == 0.002 and cfg.mode == Sampled(0.01)


@pytest.mark.parametrize(
    "argv, text, match",
    [
        (["sweep", "--trajectory", "SET2"], "[trajectory]\nkind = 'SET1'\n",
         r"--trajectory = 'SET2' conflicts with the scenario file's \[trajectory\] kind = 'SET1'"),
        (["tune", "--mode", "sampled"], "[simulation]\nmode = 'continuous'\n",
         r"--mode = 'sampled' conflicts .* mode = 'continuous'"),
        (["tune", "--dt", "2e-3"], "[simulation]\ndt = 0.001\n",
         r"--dt = 0.002 conflicts .* dt = 0.001"),
        (["sweep", "--controllers", "C2,C3,C4"], "[controllers]\nlist = ['C4']\n",
         r"--controllers = 'C2,C3,C4' conflicts"),
    ],
)  # fmt: skip
def test_a_flag_given_at_its_default_against_the_file_is_refused(tmp_path, capsys, argv, text,
                                                                 match):  # fmt: skip
    out = tmp_path / "out"
    path = _write(tmp_path, text)
    _refused(capsys, [*argv, "--scenario", str(path), "--out", str(out)], match)
    assert not out.exists()


def test_path_sweep_refuses_flags_given_at_their_defaults(tmp_path, capsys):
    path = _write(tmp_path, otter_mission([[0.0, 0.0], [20.0, 0.0]], 10.0))
    for argv in (["--trajectory", "SET2"], ["--dm-scale", "5"], ["--mode", "continuous"]):
        out = tmp_path / "out"
        _refused(capsys, ["sweep", "--scenario", str(path), *argv, "--out", str(out), "--n", "2"],
                 "does not apply")  # fmt: skip
        assert not out.exists()


def test_path_following_honours_the_sensors(tmp_path):
    # path following once ran a noisy [sensors] bit-identical to the clean run; the
    # autopilot now measures through the same noise element as the tracking laws
    from usvjax.experiments.path_run import run_path_following

    text = otter_mission([[0.0, 0.0], [20.0, 0.0]], 10.0)
    clean, _ = run_path_following(load_scenario(_write(tmp_path, text)), quiet=True)
    noisy_file = _write(tmp_path, text + "\n[sensors]\neta_std = 0.05\nseed = 3\n")
    noisy, _ = run_path_following(load_scenario(noisy_file), quiet=True)
    for kind in ("los", "ilos"):
        assert noisy[kind]["mean_abs_cross_track"] != clean[kind]["mean_abs_cross_track"]
        assert not noisy[kind]["diverged"]


def test_path_following_honours_the_model(tmp_path):
    from usvjax.experiments.path_run import run_path_following

    text = otter_mission([[0.0, 0.0], [20.0, 0.0], [20.0, 15.0]], 20.0, current_deg=90.0)
    plain = load_scenario(_write(tmp_path, text))
    other = load_scenario(_write(tmp_path, text + "\n[model]\npreset = 'otter'\nm = 100.0\n"))
    assert float(other.model.m) != float(plain.model.m)
    a, _ = run_path_following(plain, quiet=True)
    b, _ = run_path_following(other, quiet=True)
    # the autopilot's pole placement assumes the model: another model, another run
    assert a["ilos"]["mean_abs_cross_track"] != b["ilos"]["mean_abs_cross_track"]


# ------------------------------------------------------ every number bounded by the run


def test_a_sample_time_past_the_horizon_is_refused(tmp_path, capsys):
    with pytest.raises(ValueError, match="ts = 1000.* longer than the horizon"):
        check_grid(1e-3, 40.0, "sampled", 1000.0, explicit_horizon=False)
    with pytest.raises(ValueError, match="longer than the horizon"):
        usvjax.simulate("C2", "SET1", dt=1e-3, mode="sampled", ts=1000.0)
    text = "[simulation]\nmode = 'sampled'\nts = 1000.0\n[controllers]\nlist = ['C2']\n"
    _refused(capsys, ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")],
             "longer than the horizon")  # fmt: skip


def test_a_delay_past_the_horizon_is_refused(tmp_path, capsys):
    text = ("[simulation]\ndt = 0.002\nt_final = 0.02\nmode = 'sampled'\nts = 0.01\n"
            "[controllers]\nlist = ['C2']\n[sensors]\ndelay = 20.0\n")  # fmt: skip
    _refused(capsys, ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")],
             "delay of 2000 samples .* not shorter than the run's 2 samples")  # fmt: skip
    with pytest.raises(ValueError, match="not shorter than"):
        check_grid(2e-3, 0.02, Sampled(0.01, 2))
    check_grid(2e-3, 0.02, Sampled(0.01, 1))


def _scan_carry(delay):
    rollout = usvjax.make_rollout("C2", "SET1", dt=1e-3, t_final=1.0, mode=Sampled(0.01, delay))
    v = usvjax.cybership2()
    eta0, eta_dot0 = usvjax.initial_state("SET1")
    jaxpr = jax.make_jaxpr(rollout)(usvjax.pid_gains(), v, v, usvjax.disturbance(), eta0,
                                    eta_dot0)  # fmt: skip
    scan = next(e for e in jaxpr.jaxpr.eqns if e.primitive.name == "scan")
    return [v.aval.shape for v in scan.params["jaxpr"].jaxpr.invars]


def test_the_delay_buffer_is_one_array_per_leaf():
    # d carried tuple entries would make the scan's carry grow with d; a ring keeps it
    five, fifty = _scan_carry(5), _scan_carry(50)
    assert len(five) == len(fifty)
    assert (50,) in fifty and (5,) in five


@pytest.mark.parametrize(
    "table, match",
    [
        ("hs = 1e300\ntp = 1.0", r"\[environment.waves\] hs must be in \[0, 30\]"),
        ("hs = -1.0\ntp = 1.0", r"\[environment.waves\] hs must be in \[0, 30\]"),
        ("hs = 0.1\ntp = 1e6", r"\[environment.waves\] tp must be in \[0.1, 40\]"),
        ("hs = 0.1\ntp = 1.0\ngamma = 0.5", r"\[environment.waves\] gamma must be in \[1, 10\]"),
        ("hs = 0.1\ntp = 1.0\nn = 0", r"\[environment.waves\] n must be a positive integer"),
    ],
)
def test_the_sea_is_bounded_through_the_file(tmp_path, capsys, table, match):
    text = SHORT + f"[environment.waves]\n{table}\n"
    _refused(capsys, ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")], match)


def test_the_sea_has_one_rule_for_both_doors():
    for kwargs, match in (({"hs": 1e300}, "hs must be in"), ({"gamma": 0.5}, "gamma must be in"),
                          ({"tp": 100.0}, "tp must be in")):  # fmt: skip
        args = {"hs": 0.1, "tp": 1.0, "direction": 0.0, "mass": 23.8, "seed": 0} | kwargs
        with pytest.raises(ValueError, match=match):
            wave_components(**args)
    with pytest.raises(ValueError, match="sea state hs must be in"):
        SeaVariation(sea_states=((1e300, 1.0),))
    with pytest.raises(ValueError, match="gamma must be in"):
        SeaVariation(sea_states=((0.1, 1.0),), gamma=20.0)


# ------------------------------------------------------- nothing written before the end


def test_tune_from_diverging_gains_writes_nothing(tmp_path, capsys):
    out = tmp_path / "tune"
    gains = '{"C2": {"Kp": -400.0, "Kd": -50.0}}'
    argv = ["tune", "--controller", "C2", "--gains", gains, "--tune", "Ki", "--mode",
            "continuous", "--t-final", "2", "--batch", "2", "--heldout", "2", "--iters", "1",
            "--out", str(out)]  # fmt: skip
    err = _refused(capsys, argv, r"starting gains of C2 diverge on 2 of the 2 vessels")
    assert "t = " in err and not out.exists()


def test_a_fit_candidate_is_adopted_only_with_its_configuration(tmp_path):
    from tuning.table2_fit import adopted_candidate

    config = {"iters": 3, "presets": ["cybership2"], "dtype": "float64"}
    cand = {"preset": "cybership2", "loss": 0.5}
    path = tmp_path / "c.json"
    assert adopted_candidate(path, config) is None  # absent
    path.write_text(json.dumps(cand))  # another fit's file, by name alone
    assert adopted_candidate(path, config) is None
    path.write_text(json.dumps({"config": config | {"iters": 4}, "candidate": cand}))
    assert adopted_candidate(path, config) is None
    path.write_text(json.dumps({"config": config, "candidate": cand}))
    assert adopted_candidate(path, config) == cand
    path.write_text("{truncated")
    assert adopted_candidate(path, config) is None


# ---------------------------------------------------------------------- a physics sign


def test_the_wave_force_leads_the_elevation_as_linear_theory_says():
    """One component: F = -m g k a sin(w t + phi) along the wave direction (Faltinsen 1990
    ch. 3), i.e. (m g k / w) d zeta / dt, for zeta = a cos(w t + phi)."""
    mass, beta = 23.8, math.radians(30.0)
    waves = wave_components(0.2, 1.5, beta, mass, seed=3, n=1)
    w, a = float(waves.omega[0]), float(waves.amplitude[0])
    phi = math.atan2(float(waves.sin_phase[0]), float(waves.cos_phase[0]))
    k = w**2 / G
    for t in np.linspace(0.0, 3.0, 7):
        f = wave_force(waves, jnp.asarray(t))
        closed = -mass * G * k * a * math.sin(w * t + phi)
        assert float(f.x) == pytest.approx(closed * math.cos(beta), rel=1e-12, abs=1e-12)
        assert float(f.y) == pytest.approx(closed * math.sin(beta), rel=1e-12, abs=1e-12)
        assert float(f.z) == 0.0
        zeta_rate = jax.grad(lambda s: wave_elevation(waves, s))(jnp.asarray(t))
        assert float(f.x) == pytest.approx(mass * G * k / w * float(zeta_rate) * math.cos(beta),
                                           rel=1e-10, abs=1e-12)  # fmt: skip


@pytest.mark.parametrize(
    "table, match",
    [
        ("[environment.wind]\nspeed = 1e300", r"wind speed must be <= 100"),
        ("[environment.current]\nspeed = 1e9", r"\[environment.current\] speed must be <= 10"),
        ("[environment.current]\nspeed = 0.1\nsigma = 50.0", r"sigma must be <= 5"),
        ("[sensors]\neta_std = 1e9", r"\[sensors\] eta_std must be <= 1000"),
        ("[actuators]\nmax_tau = 1e300", r"\[actuators\] max_tau must be <= 1e\+09"),
        ("[actuators]\ntime_constant = [0.1, 0.1, 1e9]", r"time_constant\[2\] must be <= 1"),
        ("[vessel]\nm = 1e300", r"\[vessel\] m must be finite and within"),
        ("[vessel]\nm = 100000000000000000000000000000000000000000000000000000000000000",
         r"\[vessel\] m must be finite and within"),
        ("[initial]\neta = [1e300, 0.0, 0.0]", r"\[initial\] eta\[0\] must be finite and within"),
        ("[disturbance]\nds = 1e300", r"\[disturbance\] ds must be finite and within"),
    ],
)  # fmt: skip
def test_every_number_is_bounded(tmp_path, capsys, table, match):
    text = SHORT + table + "\n"
    _refused(capsys, ["run", str(_write(tmp_path, text)), "--out", str(tmp_path / "o")], match)
    assert not (tmp_path / "o").exists()


def test_waypoints_are_bounded(tmp_path, capsys):
    with pytest.raises(ValueError, match="speed must be <= 100"):
        usvjax.waypoint_trajectory([[0.0, 0.0], [5.0, 0.0]], 1e300, 1.0)
    with pytest.raises(ValueError, match="within 1e7 m"):
        usvjax.waypoint_trajectory([[0.0, 0.0], [1e300, 0.0]], 1.0, 1.0)
