"""Scenario files and `usvjax run`: parsing, the JSON and files written, bad files refused
with one line naming the key (exit 2, nothing written), and SET1 as `reproduce` runs it."""

import json
import math
import re
from pathlib import Path

import pytest

from tests.missions import MISSION
from usvjax.cli import main
from usvjax.config.scenario import load_scenario
from usvjax.simulation.modes import Continuous

ROOT = Path(__file__).resolve().parents[2]


def _write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def test_shipped_scenarios_parse():
    s1 = load_scenario(ROOT / "scenarios" / "set1.toml")
    assert s1.trajectory.name == "SET1" and s1.controllers == ("C1", "C2", "C3", "C4")
    assert s1.t_final is None and s1.dt == 1e-3 and s1.mode == Continuous()
    assert load_scenario(ROOT / "scenarios" / "set2.toml").trajectory.name == "SET2"
    mission = load_scenario(ROOT / "scenarios" / "waypoints.toml")
    assert mission.trajectory.name == "mission" and len(mission.trajectory.breakpoints) == 6
    following = load_scenario(ROOT / "scenarios" / "path_following.toml")
    assert [g.kind for g in following.guidance] == ["los", "ilos"]
    assert following.current == pytest.approx((0.2, math.pi / 2))
    assert mission.guidance is None and mission.current == (0.0, 0.0)


def test_run_writes_metrics_and_figures_and_prints_json_only(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", str(_write(tmp_path, MISSION)), "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)  # stdout is the JSON and nothing else
    assert set(printed) == {"C2"}
    entry = printed["C2"]
    assert set(entry) == {"miac", "mean_abs_tau", "max_abs_e", "diverged", "t_diverged",
                          "max_abs_tau_delivered", "saturated_fraction"}  # fmt: skip
    assert entry["saturated_fraction"] == [0.0, 0.0, 0.0]  # no [actuators] limit
    assert len(entry["miac"]) == 3 and entry["diverged"] is False and entry["t_diverged"] is None
    assert json.loads((out / "metrics.json").read_text()) == printed
    assert (out / "metrics.csv").read_text().count("\n") == 4  # header and three axes
    record = json.loads((out / "scenario.json").read_text())
    assert record["dtype"] == "float64" and record["scenario"]["gains"] == {"C2": {"Kd": 40.0}}
    assert {p.name for p in out.glob("*.png")} == {"tracking.png", "control_C2.png"}


@pytest.mark.parametrize(
    "change,match",
    [
        ("[simulatoin]\ndt = 0.01\n", "unknown table"),
        ("[simulation]\ndt = 0.002\nt_final = 4.0\nsteps = 3\n", r"unknown key\(s\) \['steps'\]"),
        ("[simulation]\ndt = 'fast'\n", "dt must be a number"),
        ("[simulation]\ndt = nan\n", "dt must be finite"),
        ("[simulation]\ndt = 0.002\nt_final = 4.001\n", "whole number of steps"),
        (
            "[trajectory]\nkind = 'waypoints'\npoints = [[0.0, 0.0]]\nspeed = 1.0\n"
            "turn_radius = 1.0\n",
            "at least 2 waypoints",
        ),
        (
            "[trajectory]\nkind = 'waypoints'\npoints = [[0.0, 0.0], [5.0, 0.0]]\nspeed = -1.0\n"
            "turn_radius = 1.0\n",
            "speed must be > 0",
        ),
        ("[trajectory]\nkind = 'function'\nfunction = 'no_such_module:f'\n", "--allow-import"),
        ("[trajectory]\nkind = 'SET3'\n", "unknown trajectory"),
        ("[controllers]\nlist = ['C2', 'C9']\n", "unknown controller"),
        ("[controllers]\nlist = ['C2']\n[gains.C4]\nKv = 50.0\n", "does not run"),
        ("[gains.C2]\nKq = 1.0\n", "unknown gain"),
        ("[vessel]\npreset = 'cybership2'\nmass = 3.0\n", "unknown key"),
        ("[vessel]\nm = -3.0\n", "m"),
        ("[initial]\neta = [0.0, 1.0]\n", "three numbers"),
        ("this is = not toml ]\n", "not valid TOML"),
        (
            "[simulation]\ndt = 0.01\nt_final = 4.0\n[controllers]\nlist = ['C2', 'C4']\n",
            r"dt must be <= 0\.0068",
        ),  # C4's fastest mode, checked before C2 runs
    ],
)
def test_bad_scenarios_fail_in_one_line_and_write_nothing(tmp_path, capsys, change, match):
    # a short grid first, unless the case is about the grid or the file itself
    grid = "[simulation]\ndt = 0.002\nt_final = 4.0\n"
    text = change if change.startswith(("[simulation]", "this")) else grid + change
    out = tmp_path / "out"
    assert main(["run", str(_write(tmp_path, text)), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert re.search(match, err), err
    assert not out.exists()


def test_function_trajectory_and_missing_file(tmp_path, capsys):
    text = "[trajectory]\nkind = 'function'\nfunction = 'usvjax.guidance.trajectories:SET2'\n"
    path = _write(tmp_path, text)
    assert load_scenario(path, allow_import=True).trajectory.name == "SET2"
    missing = _write(tmp_path, text.replace("trajectories:SET2", "no_such_module:f"))
    assert main(["run", str(missing), "--allow-import", "--out", str(tmp_path / "o")]) == 2
    assert "does not import" in capsys.readouterr().err
    assert main(["run", str(tmp_path / "absent.toml"), "--out", str(tmp_path / "o")]) == 2
    assert "cannot read scenario" in capsys.readouterr().err


@pytest.mark.slow
@pytest.mark.xdist_group("reproduce")  # one worker: the float64 reproduce compiles once
def test_set1_scenario_reproduces_reproduce_exactly(tmp_path, capsys):
    args = ["--no-figures", "--json"]
    assert (
        main(["run", str(ROOT / "scenarios" / "set1.toml"), "--out", str(tmp_path / "a"), *args])
        == 0
    )
    ran = json.loads(capsys.readouterr().out)
    assert main(["reproduce", "--out", str(tmp_path / "b"), *args]) == 0
    table = json.loads(capsys.readouterr().out)["SET1"]
    assert set(ran) == set(table) == {"C1", "C2", "C3", "C4"}
    for c, entry in ran.items():
        assert entry["miac"] == [table[c][a] for a in ("x", "y", "psi")], c  # bitwise


@pytest.mark.slow
def test_otter_mission_tracks_with_the_otter_gains(tmp_path, capsys):
    path = ROOT / "scenarios" / "otter.toml"
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--no-figures", "--json"]) == 0
    ran = json.loads(capsys.readouterr().out)
    assert not any(e["diverged"] for e in ran.values())
    for c in ("C3", "C4"):
        assert max(ran[c]["miac"]) < 1e-3, (c, ran[c]["miac"])
    assert max(ran["C2"]["miac"]) < 0.1, ran["C2"]["miac"]
    # the paper's CyberShip II gains on the heavier hull: C2 tracks worse on every axis
    text = path.read_text().split("[gains.C2]")[0] + '[controllers]\nlist = ["C2"]\n'
    text = text.replace('[controllers]\nlist = ["C2", "C3", "C4"]\n', "")
    paper = tmp_path / "paper_gains.toml"
    paper.write_text(text)
    assert main(["run", str(paper), "--out", str(tmp_path / "b"), "--no-figures", "--json"]) == 0
    worse = json.loads(capsys.readouterr().out)["C2"]["miac"]
    assert all(w > 2 * o for w, o in zip(worse, ran["C2"]["miac"], strict=True)), worse
