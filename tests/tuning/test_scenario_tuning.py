"""A scenario file in sweeps and tuning: `sweep --scenario` and `tune --scenario` take the
file's trajectory, grid, vessel and gains; C2 tuned on a waypoint mission (a reference
with joints, whose RK4 steps split there) has a gradient equal to central differences
and a falling loss; conflicting settings are refused in one line."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

from tuning.loss import TuningSetup, draw_batch, make_loss
from tuning.optimise import AdamConfig, adam_tune
from tuning.space import GainSpace
from usvjax.cli import main
from usvjax.config.scenario import parse_scenario
from usvjax.experiments.sweep import SweepConfig
from usvjax.experiments.variation import VariationSpec
from usvjax.simulation.modes import Continuous

#: A short mission: two legs joined by a 1 m turn, its joints at 2.21 s and 3.78 s.
FILE = {
    "simulation": {"dt": 0.01, "t_final": 5.0, "mode": "continuous"},
    "trajectory": {
        "kind": "waypoints", "points": [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]], "speed": 1.0,
        "turn_radius": 1.0, "name": "short",
    },
    "controllers": {"list": ["C2"]},
    "gains": {"C2": {"Kd": 40.0}},
}  # fmt: skip


def _toml(tmp_path, extra=""):
    text = """
[simulation]
dt = 0.01
t_final = 5.0

[trajectory]
kind = "waypoints"
points = [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]
speed = 1.0
turn_radius = 1.0
name = "short"

[controllers]
list = ["C2"]
"""
    path = tmp_path / "s.toml"
    path.write_text(text + extra)
    return path


@pytest.fixture(scope="module")
def waypoint_loss():
    scenario = TuningSetup(file=FILE, variation=VariationSpec(0.1)).validate()
    assert scenario.trajectory == "short" and scenario.mode == Continuous()
    assert scenario.dt == 0.01
    joints = scenario.setting().trajectory.breakpoints
    assert any(0 < b < 5.0 and b / 0.01 % 1 > 1e-6 for b in joints)  # steps split there
    base = parse_scenario(FILE).gains["C2"]
    from usvjax.config.gains import resolve_gains

    space = GainSpace.create("C2", base=resolve_gains("C2", base))
    loss_fn, _ = make_loss(space, scenario, draw_batch(scenario, 0, 2))
    return space, loss_fn


@pytest.mark.slow  # reverse mode through split SET2-like steps: ~35 s cold
def test_gradient_through_split_steps_matches_central_differences(waypoint_loss):
    from tuning.optimise import _jitted_value_and_grad

    space, loss_fn = waypoint_loss
    vg = _jitted_value_and_grad(loss_fn)
    theta = space.initial() + 0.05 * jnp.cos(jnp.arange(space.size))
    grad = np.asarray(vg(theta)[1])
    labels = space.labels()
    for name in ("Kp[x]", "Kd[y]", "Ki[psi]"):
        i, h = labels.index(name), 1e-5
        e = jnp.zeros_like(theta).at[i].set(h)
        fd = (float(vg(theta + e)[0][0]) - float(vg(theta - e)[0][0])) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-4, err_msg=name)


@pytest.mark.slow  # end-to-end tuning, the gradient test's program: ~40 s cold
def test_tuning_c2_on_a_waypoint_mission_lowers_the_loss(waypoint_loss):
    space, loss_fn = waypoint_loss
    hist = adam_tune(loss_fn, space.initial(), AdamConfig(iters=4, lr=0.05), 2, progress=False)
    assert hist.best_loss[-1] < hist.loss[0] and hist.rejected == 0


def test_a_field_set_against_the_file_is_refused():
    with pytest.raises(ValueError, match=r"dt = 0\.005 conflicts with the scenario file's 0\.01"):
        TuningSetup(file=FILE, dt=0.005).validate()
    with pytest.raises(ValueError, match="trajectory = 'SET1' conflicts"):
        SweepConfig(file=FILE, trajectory="SET1").validate()
    with pytest.raises(ValueError, match=r"\[model\] table"):
        SweepConfig(file=FILE | {"model": {"preset": "paper_table1"}}).validate()
    with pytest.raises(ValueError, match=r"\[disturbance\]"):
        SweepConfig(file=FILE | {"disturbance": {"dm": False}}).validate()


def test_sweep_cli_runs_a_scenario_and_records_it(tmp_path, capsys):
    out = tmp_path / "sw"
    args = ["sweep", "--scenario", str(_toml(tmp_path)), "--n", "2", "--out", str(out)]
    assert main([*args, "--no-figures", "--no-sensitivity", "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert set(summary["controllers"]) == {"C2"}
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["trajectory"] == "short" and manifest["dt"] == 0.01
    assert manifest["file"]["trajectory"]["points"] == [[0.0, 0.0], [3.0, 0.0], [3.0, 3.0]]
    # the same folder with another mission: refused, nothing adopted
    other = _toml(tmp_path, "[initial]\neta = [0.1, 0.0, 0.0]\n")
    assert main(["sweep", "--scenario", str(other), "--n", "2", "--out", str(out)]) == 2
    assert "file" in capsys.readouterr().err


@pytest.mark.parametrize(
    "command,flags,match",
    [
        ("sweep", ["--dt", "0.005", "--n", "2"], "dt = 0.005 conflicts"),
        ("sweep", ["--dtype", "float32", "--n", "2"], "--dtype float32 conflicts"),
        ("tune", ["--controller", "C2", "--gains", '{"C2": {"Kp": 50}}'], "both set the gains"),
        ("tune", ["--trajectory", "SET2"], "trajectory = 'SET2' conflicts"),
    ],
)
def test_conflicting_flags_fail_in_one_line_and_write_nothing(
    tmp_path, capsys, command, flags, match
):
    extra = "[gains.C2]\nKd = 40.0\n" if "--gains" in flags else ""
    out = tmp_path / "out"
    args = [command, "--scenario", str(_toml(tmp_path, extra)), *flags, "--out", str(out)]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and match in err, err
    assert not out.exists()


def test_a_flag_sets_what_the_file_leaves_out():
    file = {k: v for k, v in FILE.items() if k != "simulation"} | {"simulation": {"dt": 0.01}}
    cfg = SweepConfig(file=file, t_final=3.0).validate()
    assert cfg.t_final == 3.0 and cfg.dt == 0.01  # t_final: the flag's; dt: the file's
    assert TuningSetup(file=file, t_final=3.0).validate().t_final == 3.0
    with pytest.raises(ValueError, match=r"t_final = 3\.0 conflicts with the scenario file's 5\.0"):
        SweepConfig(file=FILE, t_final=3.0).validate()
