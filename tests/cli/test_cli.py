"""`usvjax reproduce` end to end on a short horizon; CLI input errors."""

import json
import subprocess
import sys

import pytest

from usvjax.cli import main

SHORT = ["--t-final", "0.4", "--dt", "2e-3"]


@pytest.mark.slow
def test_reproduce_end_to_end(tmp_path, capsys):
    out = tmp_path / "res"
    assert main(["reproduce", "--out", str(out), *SHORT, "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    on_disk = json.loads((out / "miac.json").read_text())
    assert printed == on_disk
    assert set(on_disk) == {"SET1", "SET2"}
    for traj in ("SET1", "SET2"):
        assert set(on_disk[traj]) == {"C1", "C2", "C3", "C4"}
        for entry in on_disk[traj].values():
            assert set(entry) == {"x", "y", "psi"}
            assert all(v > 0 for v in entry.values())
    for name in ("table2.md", "table2.csv", "table3.md", "table3.csv", "config.json"):
        assert (out / name).stat().st_size > 0
    table2 = (out / "table2.md").read_text()
    assert "not run" not in table2 and "0.0246" in table2  # the paper's C2 x value
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert len(pngs) == 8, pngs  # per SET: tracking, C4 control, observer, RBFNN


def test_reproduce_reports_divergence(tmp_path, capsys):
    gains = tmp_path / "gains.json"
    gains.write_text(json.dumps({"C2": {"Kp": -400.0, "Kd": -50.0}}))
    out = tmp_path / "res"
    rc = main(
        [
            "reproduce",
            "--out",
            str(out),
            "--t-final",
            "3",
            "--dt",
            "2e-3",
            "--no-figures",
            "--gains",
            str(gains),
            "--controllers",  # only C2's rows are asserted
            "C2",
        ]
    )
    assert rc == 0
    miac = json.loads((out / "miac.json").read_text())
    assert miac["SET1"]["C2"]["x"] is None and miac["SET1"]["C2"]["diverged_at"] > 0
    assert "diverged at t=" in (out / "table2.md").read_text()
    assert "DIVERGED" in capsys.readouterr().err


def test_run_all_hands_over_each_trajectory_once_its_runs_are_done():
    from usvjax.experiments.reproduce import ReproduceConfig, run_all

    # the rollouts of the test above (a history run's length is structure)
    cfg = ReproduceConfig(t_final=3.0, dt=2e-3, figures=False, controllers=("C2",)).validate()
    handed = []
    results = run_all(cfg, True, on_trajectory=lambda tr, per: handed.append((tr, per)))
    assert sorted(tr for tr, _ in handed) == ["SET1", "SET2"]
    for tr, per_ctrl in handed:
        assert list(per_ctrl) == ["C2"] and per_ctrl["C2"] is results[tr]["C2"]


@pytest.mark.parametrize(
    "args,match",
    [
        (["--dt", "-1"], "positive"),
        (["--dt", "abc"], "number"),
        (["--mode", "sampled", "--ts", "0.0015"], "multiple"),
        (["--ts", "0.01"], "--ts needs --mode sampled"),
        (["--preset", "titanic"], "invalid choice"),
        (["--dt", "0.05"], "RK4"),
    ],
)
def test_cli_bad_input(tmp_path, args, match, capsys):
    argv = ["reproduce", "--out", str(tmp_path), "--t-final", "0.1", "--no-figures", *args]
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse errors
        rc = exc.code
    assert rc == 2
    assert match in capsys.readouterr().err


def test_module_entry_point_help():
    proc = subprocess.run(
        [sys.executable, "-m", "usvjax", "reproduce", "--help"],
        capture_output=True,
        text=True,
        check=True,
    )
    assert "--preset" in proc.stdout


def test_version_from_both_entry_points():
    import usvjax

    for cmd in ([sys.executable, "-m", "usvjax", "--version"], ["usvjax", "--version"]):
        proc = subprocess.run(cmd, capture_output=True, text=True, check=True)
        assert proc.stdout.strip() == f"usvjax {usvjax.__version__}"
