"""Extension points: registries, entry points, and the example PD plugin in every tool."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import usvjax
from usvjax.cli import main
from usvjax.registry import Registry

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "custom_controller"


@pytest.fixture
def pd_registered(monkeypatch):
    """The example's PD controller registered in-process, removed afterwards."""
    monkeypatch.syspath_prepend(str(EXAMPLE))
    import usvjax_pd

    usvjax.register_controller(usvjax_pd.PD, replace=True)
    yield usvjax_pd.PD
    usvjax.CONTROLLERS.unregister("PD")


def test_registry_names_are_case_insensitive_and_taken_names_refused():
    reg = Registry("thing", "usvjax.test-things", int)
    reg.register("Alpha", 1)
    assert reg.lookup("alpha") == 1 and "ALPHA" in reg and list(reg) == ["Alpha"]
    with pytest.raises(ValueError, match="already registered"):
        reg.register("ALPHA", 2)
    reg.register("alpha", 2, replace=True)
    assert reg["Alpha"] == 2
    with pytest.raises(TypeError, match="must be a int"):
        reg.register("beta", "not an int")
    with pytest.raises(ValueError, match="non-empty word"):
        reg.register("a,b", 3)
    with pytest.raises(ValueError, match=r"unknown thing 'gamma'; choose one of \['alpha'\]"):
        reg.lookup("gamma")


def _fake_distribution(root: Path, group: str, entries: dict[str, str]) -> None:
    dist = root / "fake_plugin-0.1.dist-info"
    dist.mkdir()
    (dist / "METADATA").write_text("Metadata-Version: 2.1\nName: fake-plugin\nVersion: 0.1\n")
    lines = [f"[{group}]"] + [f"{k} = {v}" for k, v in entries.items()]
    (dist / "entry_points.txt").write_text("\n".join(lines) + "\n")


def test_entry_points_load_on_first_use_and_a_broken_one_only_warns(tmp_path, monkeypatch):
    (tmp_path / "fake_plugin_mod.py").write_text("VALUE = 42\n")
    group = "usvjax.test-entry-points"
    _fake_distribution(
        tmp_path, group, {"good": "fake_plugin_mod:VALUE", "broken": "no_such_module:X"}
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    reg = Registry("number", group, int)
    assert not reg._loaded  # nothing loaded at construction (import time)
    with pytest.warns(UserWarning, match="'broken'.*not loaded"):
        assert reg.lookup("GOOD") == 42
    assert list(reg) == ["good"]


def test_every_tool_reads_the_controller_registry(pd_registered):
    from tuning.space import GainSpace

    assert usvjax.get_controller("pd") is pd_registered
    assert "PD" in usvjax.CONTROLLERS
    assert GainSpace.create("PD").labels() == [f"{g}[{a}]" for g in "Kp Kd".split()
                                               for a in ("x", "y", "psi")]  # fmt: skip
    narrow = usvjax.PID.replace(ranges={"Kp": (1.0, 500.0)})
    with pytest.raises(ValueError, match="leave its valid range"):
        GainSpace.create(narrow, bounds={"Kp": (0.5, 200.0)})
    # not a paper row: the default reproduce set stays the paper's four
    assert usvjax.controllers.paper_controllers() == ("C1", "C2", "C3", "C4")
    assert usvjax.controllers.controller_color("PD") == "tab:red"


def test_controller_declarations_are_checked():
    with pytest.raises(ValueError, match="low < high"):
        usvjax.PID.replace(ranges={"Kp": (1.0, 0.0)})
    with pytest.raises(TypeError, match="law must be callable"):
        usvjax.PID.replace(law=None)
    with pytest.raises(ValueError, match="configuration, not gains"):
        from tuning.space import GainSpace

        GainSpace.create("C4", tuned=("Kv", "input_scale"))


def test_pd_plugin_in_reproduce_tables_and_json(pd_registered, tmp_path, capsys):
    # C2's programs are those of test_cli.py's reproduce test (gains are arguments)
    args = ["reproduce", "--controllers", "C2,PD", "--t-final", "3", "--dt", "2e-3",
            "--no-figures", "--json", "--out", str(tmp_path)]  # fmt: skip
    assert main(args) == 0
    miac = json.loads(capsys.readouterr().out)
    assert set(miac["SET1"]) == set(miac["SET2"]) == {"C2", "PD"}
    assert all(v > 0 for v in miac["SET1"]["PD"].values())
    table2 = (tmp_path / "table2.md").read_text()
    assert "| PD | x |" in table2 and "| C1 | x | not run |" in table2


@pytest.mark.slow
def test_pd_plugin_installed_by_pip_is_found_by_its_entry_point(tmp_path):
    """``pip install`` the example into a folder, then the CLI finds PD with no code run."""
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--target", str(target),
         str(EXAMPLE)],
        check=True, capture_output=True,
    )  # fmt: skip
    runs = {
        "reproduce": ["reproduce", "--controllers", "C2,PD", "--t-final", "5", "--no-figures"],
        "sweep": ["sweep", "--controllers", "PD", "--n", "8", "--t-final", "2", "--no-figures",
                  "--no-sensitivity"],
        "tune": ["tune", "--controller", "PD", "--iters", "2", "--batch", "2", "--heldout", "2",
                 "--t-final", "1", "--no-figures"],
    }  # fmt: skip
    # the command, as installed (python -m usvjax), finds the plugin on PYTHONPATH; its
    # processes share the test run's compilation cache (conftest.py)
    env = dict(os.environ, PYTHONPATH=str(target))
    for name, args in runs.items():
        out = tmp_path / name
        proc = subprocess.run(
            [sys.executable, "-m", "usvjax", *args, "--out", str(out), "--json"],
            capture_output=True, text=True, env=env,
        )  # fmt: skip
        assert proc.returncode == 0, proc.stderr[-2000:]
        json.loads(proc.stdout)  # --json: JSON only
        assert "PD" in proc.stdout
    assert set(json.loads((tmp_path / "reproduce" / "miac.json").read_text())["SET1"]) == {
        "C2", "PD"
    }  # fmt: skip
    tuned = json.loads((tmp_path / "tune" / "gains.json").read_text())
    assert set(tuned) == {"PD"} and set(tuned["PD"]) == {"Kp", "Kd"}
    assert np.all(np.asarray(tuned["PD"]["Kp"]) > 0)
