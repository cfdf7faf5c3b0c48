"""Vessels from data: logs read strictly, the equation-error start and the multiple-
shooting fit recover the coefficients that generated a run, and ``usvjax identify`` writes
a vessel file a scenario takes, refusing a bad spec before any work."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tests.compiles import compiles
from usvjax.cli import main
from usvjax.config.scenario import load_scenario
from usvjax.identification import (
    Log,
    equation_error,
    fit_simulation_error,
    get_input_model,
    read_log,
    replay,
    write_log,
)

MODEL = get_input_model("otter_propellers")
START = usvjax.make_vessel("otter")
#: the "boat": the Otter preset with other damping, and PVS's quadratic yaw damping
#: (10 N_r, usvjax.vessels.otter_hull), which the preset leaves out
TRUE = START._replace(X_u=START.X_u * 1.3, Y_v=START.Y_v * 0.8, N_r=START.N_r * 1.5,
                      N_rr=10 * START.N_r)  # fmt: skip
FREE = ("X_u", "Y_v", "N_r", "N_rr")
STEP, N = 0.1, 400


def _run(seed, noise=(0.004, 0.004, 0.002), boat=TRUE):
    """A logged run of ``boat`` under piecewise-constant propeller speeds, with sensor noise."""
    rng = np.random.default_rng(seed)
    n = np.repeat(rng.uniform(20.0, 90.0, size=(N // 40 + 1, 2)), 40, axis=0)[:N]
    eta, nu = (np.asarray(a) for a in replay(boat, MODEL, n, np.zeros(3),
                                             np.array([1.0, 0.0, 0.0]), STEP, 10))  # fmt: skip
    nu = nu + rng.normal(0.0, noise, nu.shape)
    return Log(STEP * np.arange(N), eta, nu, n, f"run{seed}")


@pytest.fixture(scope="module")
def runs():
    return [_run(1), _run(2)]


def test_a_log_round_trips_and_refuses_bad_rows(tmp_path, runs):
    path = write_log(tmp_path / "a.csv", runs[0], MODEL.columns)
    back = read_log(path, MODEL.columns)
    np.testing.assert_array_equal(back.nu, runs[0].nu)
    np.testing.assert_allclose(back.t, runs[0].t, rtol=0, atol=1e-12)
    text = path.read_text().splitlines()
    (tmp_path / "tail.csv").write_text("\n".join(text + [",,,,,,,,", ",,,,,,,,"]) + "\n")
    assert len(read_log(tmp_path / "tail.csv", MODEL.columns).t) == N  # empty tail dropped
    bad = text[:]
    bad[5] = bad[5].replace(bad[5].split(",")[4], "nan", 1)
    (tmp_path / "nan.csv").write_text("\n".join(bad) + "\n")
    with pytest.raises(ValueError, match="row 6 column u"):
        read_log(tmp_path / "nan.csv", MODEL.columns)
    with pytest.raises(ValueError, match="no column 'n3'"):
        read_log(path, ("n1", "n3"))
    renamed = text[:]
    renamed[0] = renamed[0].replace("u,", "u_velo [m/s],")
    (tmp_path / "renamed.csv").write_text("\n".join(renamed) + "\n")
    got = read_log(tmp_path / "renamed.csv", MODEL.columns, {"u": "u_velo [m/s]"})
    np.testing.assert_array_equal(got.nu, runs[0].nu)


def test_equation_error_recovers_noise_free_coefficients():
    clean = _run(3, noise=(0.0, 0.0, 0.0))
    fitted = equation_error(START, MODEL, [clean], FREE)
    for name in FREE:  # central differences of nu at 10 Hz: second-order small
        assert float(getattr(fitted, name)) == pytest.approx(float(getattr(TRUE, name)), rel=0.03)


def test_multiple_shooting_recovers_the_coefficients_from_noisy_runs(runs):
    start = equation_error(START, MODEL, runs, FREE)
    res = fit_simulation_error(start, MODEL, runs, FREE, window=51, substeps=10, iters=15)
    assert res.cost[-1] <= res.cost[0]
    for name, value, se in zip(res.names, res.values, res.stderr, strict=True):
        true = float(getattr(TRUE, name))
        assert value == pytest.approx(true, rel=0.05), name
        assert 0 < se < 0.1 * abs(true), name
    assert np.allclose(np.diag(res.corr), 1.0)
    # the start was the preset: the fit moved every coefficient towards the truth
    for name in FREE:
        true, before = float(getattr(TRUE, name)), float(getattr(START, name))
        assert abs(float(getattr(res.vessel, name)) - true) < abs(before - true), name


def test_a_fit_of_another_boat_compiles_nothing_and_finds_that_boat(runs):
    """The runs, the start and the weights are arguments of the fit's programs: after a
    fit, one of another boat's runs (as many samples: the same windows) compiles nothing
    and recovers that boat, which programs holding the first runs as constants would not."""
    fit_simulation_error(START, MODEL, runs, FREE, window=51, substeps=10, iters=1)
    other = TRUE._replace(X_u=TRUE.X_u * 0.8, N_r=TRUE.N_r * 0.7, N_rr=TRUE.N_rr * 1.2)
    clean = [_run(seed, noise=(0.0, 0.0, 0.0), boat=other) for seed in (5, 6)]
    found = {}

    def fit():
        start = equation_error(START, MODEL, clean, FREE)
        found["fit"] = fit_simulation_error(start, MODEL, clean, FREE, window=51, substeps=10,
                                            iters=8)  # fmt: skip
        return found["fit"].values

    assert compiles(fit) == 0
    for name, value in zip(found["fit"].names, found["fit"].values, strict=True):
        assert value == pytest.approx(float(getattr(other, name)), rel=1e-4), name


def _spec(tmp_path, runs, **identify):
    for log in runs:
        write_log(tmp_path / f"{log.name}.csv", log, MODEL.columns)
    table = {"inputs": '"otter_propellers"', "free": json.dumps(list(FREE)), "window": 5.0,
             "iters": 10} | identify  # fmt: skip
    lines = ["[vessel]", 'preset = "otter"', "[identify]"]
    lines += [f"{k} = {v}" for k, v in table.items()]
    lines += ["[identify.bounds]", "N_rr = [-1000.0, 0.0]"]
    lines += ["[[run]]", f'file = "{runs[0].name}.csv"',
              "[[run]]", f'file = "{runs[1].name}.csv"', "heldout = true"]  # fmt: skip
    path = tmp_path / "spec.toml"
    path.write_text("\n".join(lines) + "\n")
    return path


def test_identify_writes_a_vessel_a_scenario_takes(tmp_path, runs, capsys):
    spec = _spec(tmp_path, runs)
    out = tmp_path / "out"
    assert main(["identify", str(spec), "--out", str(out), "--json", "--no-cache"]) == 0
    report = json.loads(capsys.readouterr().out)  # --json: JSON only on stdout
    for name in FREE:
        c = report["coefficients"][name]
        assert c["value"] == pytest.approx(float(getattr(TRUE, name)), rel=0.05), name
    held = report["runs"]["run2.csv"]
    assert held["role"] == "heldout" and held["rms_u"] < 0.02 and held["rms_position"] < 1.0
    for name in ("vessel.toml", "report.json", "prediction.png", "coefficients.png"):
        assert (out / name).exists(), name
    scenario = tmp_path / "boat.toml"
    scenario.write_text('[vessel]\nfile = "out/vessel.toml"\n[controllers]\nlist = ["C2"]\n'
                        "[simulation]\nt_final = 1.0\ndt = 0.01\n")  # fmt: skip
    sc = load_scenario(scenario)
    assert float(sc.plant.N_rr) == report["coefficients"]["N_rr"]["value"]
    assert "file" not in sc.source["vessel"]  # the numbers travel, not the path


def test_a_bad_spec_is_refused_in_one_line_before_any_work(tmp_path, runs, capsys):
    for bad, message in (({"free": '["X_u", "wobble"]'}, "not VesselParams"),
                         ({"inputs": '"sails"'}, "unknown input model"),
                         ({"window": 1000.0}, "longer than every training run"),
                         ({"hold": '"cubic"'}, "hold must be")):  # fmt: skip
        spec = _spec(tmp_path, runs, **bad)
        out = tmp_path / "never"
        assert main(["identify", str(spec), "--out", str(out), "--no-cache"]) == 2
        err = capsys.readouterr().err.strip()
        assert message in err and len(err.splitlines()) == 1, err
        assert not out.exists()


def test_replay_is_the_ode_under_held_inputs_as_solve_ivp_integrates_it():
    import jax
    from scipy.integrate import solve_ivp

    from usvjax.vessels.hull import Heading, body_acceleration

    @jax.jit
    def f(y, u):
        heading = Heading.of(y[2])
        nu = usvjax.Vec3.of(y[3:])
        zero = usvjax.Vec3(0.0, 0.0, 0.0)
        nu_dot = body_acceleration(TRUE, heading, nu, MODEL.force(u, MODEL.coefficients), zero)
        return jnp.concatenate([jnp.stack(list(heading.to_earth(nu))), jnp.stack(list(nu_dot))])

    rng = np.random.default_rng(5)
    n = rng.uniform(10.0, 90.0, size=(21, 2))  # a new command every sample
    y = np.array([0.0, 0.0, 0.3, 1.2, 0.1, 0.05])
    ref = [y]
    for k in range(20):  # zero-order hold: each interval with its sample's command
        sol = solve_ivp(lambda t, y, u=n[k]: np.asarray(f(y, u)), (0.0, STEP), y,
                        rtol=1e-11, atol=1e-12)  # fmt: skip
        y = sol.y[:, -1]
        ref.append(y)
    ref = np.array(ref)
    eta, nu = replay(TRUE, MODEL, n, ref[0, :3], ref[0, 3:], STEP, 10)
    np.testing.assert_allclose(np.asarray(eta), ref[:, :3], rtol=0, atol=1e-7)
    np.testing.assert_allclose(np.asarray(nu), ref[:, 3:], rtol=0, atol=1e-7)


def test_a_scenario_replays_a_log_and_refuses_a_controller_beside_it(tmp_path, runs, capsys):
    write_log(tmp_path / "run1.csv", runs[0], MODEL.columns)
    boat = ", ".join(f"{k} = {float(getattr(TRUE, k))!r}" for k in FREE).replace(", ", "\n")
    for name, vessel in (("true", boat), ("preset", "")):
        (tmp_path / f"{name}.toml").write_text(
            f'[vessel]\npreset = "otter"\n{vessel}\n'
            '[replay]\nlog = "run1.csv"\ninputs = "otter_propellers"\n'
        )  # fmt: skip
        assert main(["run", str(tmp_path / f"{name}.toml"), "--out", str(tmp_path / name),
                     "--json", "--no-figures", "--no-cache"]) == 0  # fmt: skip
        printed = json.loads(capsys.readouterr().out)  # --json: JSON only on stdout
        assert printed == json.loads((tmp_path / name / "metrics.json").read_text())
    true, preset = (json.loads((tmp_path / n / "metrics.json").read_text())["replay"]
                    for n in ("true", "preset"))  # fmt: skip
    # the generating coefficients reproduce the log to its noise; the preset does not
    assert true["rms_u"] < 0.006 and true["rms_r"] < 0.003
    assert preset["rms_position"] > 20 * true["rms_position"]
    table = np.loadtxt(tmp_path / "true" / "replay.csv", delimiter=",", skiprows=1)
    np.testing.assert_array_equal(table[:, 4:7], runs[0].nu)  # measured beside simulated
    (tmp_path / "both.toml").write_text(
        '[replay]\nlog = "run1.csv"\ninputs = "otter_propellers"\n[controllers]\nlist = ["C2"]\n'
    )
    assert main(["run", str(tmp_path / "both.toml"), "--out", str(tmp_path / "x")]) == 2
    assert "do not apply" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


@pytest.mark.slow  # five fits, four of 14 windows (one program) and one of 56: about 35 s
def test_the_standard_errors_shrink_as_one_over_the_root_of_the_data():
    # four times the runs: half the standard errors (module docstring of
    # usvjax.identification.fit, step 3). Runs differ in how much they excite each
    # coefficient, so the two-run errors are averaged over the four disjoint pairs of
    # the eight runs rather than taken from one pair
    def stderr(seeds):
        logs = [_run(seed) for seed in seeds]
        start = equation_error(START, MODEL, logs, FREE)
        return fit_simulation_error(start, MODEL, logs, FREE, window=51, substeps=10,
                                    iters=15).stderr  # fmt: skip

    pairs = np.mean([stderr((2 * i + 1, 2 * i + 2)) for i in range(4)], axis=0)
    ratio = pairs / stderr(range(1, 9))
    assert np.all((ratio > 1.8) & (ratio < 2.3)), ratio


@pytest.mark.slow  # twelve fits of one program (14 windows each): about 50 s
def test_the_standard_errors_cover_the_truth():
    """Over 12 independent pairs of noisy runs, the truth lies within two standard errors
    of 85 % or more of the 48 fitted values (95 % for exact standard errors; 79 % when
    the windows started from the measured samples and one residual variance was pooled),
    and the errors in units of their standard error have an RMS below 1.4 (1 for exact
    ones; 1.9 then)."""
    z = []
    for rep in range(12):
        logs = [_run(100 + 2 * rep), _run(101 + 2 * rep)]
        start = equation_error(START, MODEL, logs, FREE)
        res = fit_simulation_error(start, MODEL, logs, FREE, window=51, substeps=10, iters=15)
        true = np.array([float(getattr(TRUE, name)) for name in res.names])
        z.append((res.values - true) / res.stderr)
    z = np.array(z)
    assert np.mean(np.abs(z) < 2) >= 0.85, np.round(z, 2)
    assert np.sqrt(np.mean(z**2)) < 1.4, np.round(z, 2)
