"""The network study and the Table 2 fit: their pieces fast, the small runs in the slow set."""

import json
from dataclasses import replace

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tuning import rbf_study, table2_fit
from tuning.rbf_study import SMALL, StudyConfig, _ratio_stats, markdown_table, variants_of
from tuning.table2_fit import FitConfig, _candidate, _levenberg_marquardt, _z_zero_init
from usvjax.simulation.modes import Sampled


def test_every_map_has_the_three_c4_variants_against_the_right_c3():
    v = variants_of(("paper", "scaled"))
    names = [x[0] for x in v]
    assert names[:2] == ["C3", "C3 tuned"] and len(v) == 2 + 3 * 2
    for name, controller, input_map, tuned, baseline in v[2:]:
        assert controller == "C4" and input_map in name
        assert baseline == ("C3" if tuned is None else "C3 tuned")
        if tuned is not None and "network" in name:
            assert {"centres", "width"} <= set(tuned)


def test_ratio_statistics_and_the_beats_rule():
    c3 = {"miac": np.ones((4, 3)), "diverged": np.zeros(4, bool)}
    c4 = {"miac": np.array([[0.5, 0.995, 1.5]] * 3 + [[0.7, 0.995, 1.5]]),
          "diverged": np.array([False, False, False, True])}  # fmt: skip
    r = _ratio_stats(c4, c3)
    assert r["n"] == 3  # the diverged vessel is left out of both
    np.testing.assert_allclose(r["mean"], [0.5, 0.995, 1.5])
    # x: 50 % better; y: 0.5 % better with no spread is below the 1 % floor; psi: worse
    assert r["beats"] == [True, False, False] and r["worse"] == [False, False, True]
    spread = {"miac": np.array([[0.2, 1, 1], [1.6, 1, 1]]), "diverged": np.zeros(2, bool)}
    r = _ratio_stats(spread, {"miac": np.ones((2, 3)), "diverged": np.zeros(2, bool)})
    assert r["mean"][0] == pytest.approx(0.9) and not r["beats"][0]  # 10 % < spread 0.7
    none = _ratio_stats(c4, {"miac": np.ones((4, 3)), "diverged": np.ones(4, bool)})
    assert none["n"] == 0 and none["mean"] == [None] * 3


def test_markdown_table_marks_beats_worse_and_diverged():
    ratios = {"C4 x": {"mean": [0.5, 1.5, None], "std": [0.1, 0.1, None],
                       "beats": [True, False, False], "worse": [False, True, False]}}  # fmt: skip
    study = {"conditions": [{"trajectory": "SET1", "condition": "hard", "mode": "sampled",
                             "ratios": ratios}]}  # fmt: skip
    row = markdown_table(study).splitlines()[-1]
    assert row == "| SET1 hard sampled | C4 x | 0.500 +- 0.100* | 1.500 +- 0.100! | diverged |"


@pytest.mark.parametrize(
    "change, match",
    [
        (dict(maps=("paper", "nets")), "maps"),
        (dict(trajectories=()), "trajectories"),
        (dict(conditions=("calm",)), "conditions"),
        (dict(iters=0), "iters"),
        (dict(tune_horizon=(20.0,)), "one value per trajectory"),
        (dict(tune_horizon=(20.0, -1.0)), "tune_horizon"),
        (dict(eval_t_final=float("nan")), "eval_t_final"),
        (dict(modes=("sampled",)), "sample time"),
        (dict(modes=(Sampled(0.01), Sampled(0.02))), "two of one kind"),
        (dict(modes=()), "modes"),
        (dict(tune_mode=Sampled(-0.01)), "ts"),
    ],
)
def test_bad_study_config(change, match):
    with pytest.raises(ValueError, match=match):
        replace(StudyConfig(), **change).validate()


def test_the_study_holds_mode_objects_and_records_them_as_runs_do():
    cfg = StudyConfig(modes=(Sampled(0.02), usvjax.Continuous())).validate()
    assert cfg.modes == (Sampled(0.02), usvjax.Continuous())
    record = json.loads(json.dumps(cfg.to_dict()))
    assert record["modes"] == [{"mode": "sampled", "ts": 0.02}, {"mode": "continuous", "ts": None}]
    assert record["tune_mode"] == {"mode": "sampled", "ts": 0.01} and "ts" not in record


def test_study_cli_refuses_before_any_work(tmp_path, capsys):
    out = tmp_path / "s"
    assert rbf_study.main(["--out", str(out), "--iters", "0"]) == 2
    assert "iters" in capsys.readouterr().err and not out.exists()
    out.mkdir()
    recorded = {"study": "rbf", **SMALL.to_dict(), "dtype": "float64"}
    (out / "study_config.json").write_text(json.dumps(recorded))
    assert rbf_study.main(["--out", str(out), "--iters", "4"]) == 2  # another configuration
    assert "iters" in capsys.readouterr().err and sorted(p.name for p in out.iterdir()) == [
        "study_config.json"
    ]
    # the same study run in float32: its numbers are not these
    (out / "study_config.json").write_text(json.dumps(recorded | {"dtype": "float32"}))
    assert rbf_study.main(["--out", str(out), "--small"]) == 2
    assert "dtype" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["study_config.json"]


@pytest.mark.parametrize("module", ["rbf_study", "table2_fit"])
def test_the_command_lines_run_in_float64(tmp_path, module):
    """Like ``usvjax``'s CLI, the study and the fit switch float64 on (a fresh process
    without ``JAX_ENABLE_X64``; an output path that is a file stops each before any work)."""
    import os
    import subprocess
    import sys

    blocker = tmp_path / "a_file"
    blocker.write_text("")
    code = (f"import sys, jax; from tuning import {module}; "
            f"rc = {module}.main(['--out', sys.argv[1], '--small']); "
            "print(rc, jax.config.jax_enable_x64)")  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    proc = subprocess.run([sys.executable, "-c", code, str(blocker)], capture_output=True,
                          text=True, env=env, check=True)  # fmt: skip
    assert proc.stdout.split() == ["2", "True"], proc.stdout + proc.stderr


def test_levenberg_marquardt_fits_an_exponential_in_the_box():
    t = np.linspace(0, 1, 12)
    target = np.log(3.0 * np.exp(-2.0 * t))

    def value_and_jac(x):
        y = x[0] - np.exp(x[1]) * t  # log(a e^{-b t}) with x = (log a, log b)
        J = np.stack([np.ones_like(t), -np.exp(x[1]) * t], axis=1)
        return y, J

    x, r, _ = _levenberg_marquardt(value_and_jac, np.zeros(2), -5 * np.ones(2), 5 * np.ones(2),
                                   target, 30)  # fmt: skip
    np.testing.assert_allclose(np.exp(x), [3.0, 2.0], rtol=1e-6)
    assert r @ r < 1e-12
    # a box that excludes the optimum: the fit stops on the bound
    x, _, _ = _levenberg_marquardt(value_and_jac, np.zeros(2), -5 * np.ones(2),
                                   np.array([0.5, 5.0]), target, 30)  # fmt: skip
    assert x[0] == pytest.approx(0.5)


def test_identifiability_of_a_parameter_nothing_depends_on():
    J = np.zeros((12, 3))
    J[:, 0] = 1.0
    J[:6, 1] = 2.0
    lo, hi = -np.ones(3), np.ones(3)
    c = _candidate("cybership2", None, "estimate_zero", ["a", "b", "c"], np.array([0, 0, 1.0]),
                   0.1 * np.ones(12), np.ones(12), J, lo, hi)  # fmt: skip
    ident = c["identifiability"]
    assert ident["c"]["sensitivity"] == 0 and ident["c"]["stderr_log"] == float("inf")
    assert ident["c"]["at_bound"] and not ident["a"]["at_bound"]
    assert ident["b"]["sensitivity"] == pytest.approx(2 * 6**0.5)
    assert c["loss"] == pytest.approx(0.01) and c["ratio_per_entry"]["C1.x"] == pytest.approx(
        np.exp(0.1)
    )
    bad = _candidate("cybership2", 0.05, "Z_zero", ["a"], np.zeros(1), np.full(12, np.inf),
                     np.ones(12), np.ones((12, 1)), lo[:1], hi[:1])  # fmt: skip
    assert bad["loss"] is None and bad["diverged"]


def test_observer_started_at_z_zero():
    c4 = _z_zero_init(usvjax.ASMC)
    g = usvjax.smc_gains()
    ref0 = usvjax.SET1(0.0)
    state = c4.init(g, usvjax.cybership2(), ref0, ref0.eta_d, ref0.eta_d_dot)
    np.testing.assert_array_equal(jnp.asarray(state.Z), np.zeros(3))
    ours = usvjax.ASMC.init(g, usvjax.cybership2(), ref0, ref0.eta_d, ref0.eta_d_dot)
    assert np.all(np.asarray(jnp.asarray(ours.Z))[:2] != 0)  # -H^-1 eta_dot(0), surge and sway


def test_bad_fit_config_exits_2(tmp_path, capsys):
    with pytest.raises(ValueError, match="samplings"):
        replace(FitConfig(), samplings=(0.02,)).validate()
    with pytest.raises(ValueError, match="iters"):
        replace(FitConfig(), iters=0).validate()
    with pytest.raises(SystemExit) as err:
        table2_fit.main(["--out", str(tmp_path / "f"), "--bogus"])
    assert err.value.code == 2 and not (tmp_path / "f").exists()


@pytest.mark.slow  # ~2 min cold: three tuning runs and two evaluations compile
@pytest.mark.xdist_group("rbf_study")  # notebook 06 runs the same (tests/docs/test_notebooks.py)
def test_small_study_end_to_end(tmp_path, capsys):
    out = tmp_path / "study"
    assert rbf_study.main(["--small", "--out", str(out), "--json"]) == 0
    study = json.loads(capsys.readouterr().out)
    assert {p.name for p in out.iterdir()} >= {"study.json", "study.md", "c4_over_c3.png",
                                                "study_config.json", "tune"}  # fmt: skip
    assert [c["mode"] for c in study["conditions"]] == ["continuous", "sampled"]
    for c in study["conditions"]:
        assert set(c["ratios"]) == {"C4 scaled", "C4 scaled tuned gains",
                                    "C4 scaled tuned gains+network"}  # fmt: skip
        for name, r in c["ratios"].items():
            v, b = c["variants"][name], c["variants"][r["baseline"]]
            assert r["n"] == SMALL.heldout and v["n_diverged"] == 0
            # the ratio of means and the mean of ratios agree to the spread
            approx = np.array(v["miac_mean"]) / np.array(b["miac_mean"])
            assert np.all(np.abs(approx - r["mean"]) <= 3 * np.array(r["std"]) + 1e-3)


@pytest.mark.slow  # ~1 min cold: one program of four rollouts and their Jacobian
@pytest.mark.xdist_group("rbf_study")
def test_small_fit_end_to_end(tmp_path, capsys):
    assert table2_fit.main(["--small", "--out", str(tmp_path), "--json"]) == 0
    fit = json.loads(capsys.readouterr().out)
    assert len(fit["candidates"]) == 2 and fit["best"]["loss"] <= fit["best"]["loss_initial"]
    assert json.loads((tmp_path / "fit.json").read_text()) == fit
    b = fit["best"]
    assert set(b["params"]) == set(table2_fit.CONTINUOUS) and len(b["ratio_per_entry"]) == 12
