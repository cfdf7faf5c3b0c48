"""The Esso Osaka free-running tests (../shared/data/esso_osaka beside the checkout, CC
BY-NC 4.0, never copied here): the MMG start fitted to three zigzags predicts a held-out
zigzag better than the start, and the held-out berthing runs in 30 s windows, and the
fitted ship runs under the path autopilot on its own propeller and rudder; skipped where
the data is absent."""

import os
import tomllib
from pathlib import Path

import numpy as np
import pytest

from usvjax.experiments.identify import predict_run, run_identify
from usvjax.experiments.predict import vessel_of_argument
from usvjax.experiments.replay_run import replay_errors
from usvjax.identification.data import data_of
from usvjax.identification.predict import predict_windows, summarise
from usvjax.identification.spec import parse_spec

ROOT = Path(__file__).resolve().parents[2]
SPEC = ROOT / "examples" / "identify" / "esso_osaka.toml"
VALIDATION = ROOT / "examples" / "identify" / "esso_osaka_validation.toml"
#: USVJAX_ESSO_OSAKA: the dataset's folder, where it is not beside the checkout
DATA = Path(os.environ.get("USVJAX_ESSO_OSAKA", ROOT.parent / "shared/data/esso_osaka")) / "data"

pytestmark = [
    pytest.mark.slow,
    pytest.mark.skipif(not DATA.is_dir(), reason="the Esso Osaka data is not beside the checkout"),
]


def _moved(path: str) -> str:
    """A spec's path to the dataset, moved to where the data is."""
    return str(DATA / path.split("esso_osaka/data/", 1)[1])


def test_the_fit_predicts_held_out_runs_better_than_its_start(tmp_path):
    data = tomllib.loads(SPEC.read_text())
    for run in data["run"]:
        run["file"] = _moved(run["file"])
    spec = parse_spec(data, SPEC.parent)
    report = run_identify(spec, tmp_path / "out", progress=False, figures=False)
    held = next(g for g in spec.heldout if g.name.startswith("zigzag"))
    before = replay_errors(held, *predict_run(spec.vessel, spec, held))
    after = report["runs"][held.name]
    assert after["rms_u"] < 0.5 * before["rms_u"]
    assert after["rms_position"] < before["rms_position"]
    assert report["cost"][-1] < report["cost"][0]
    assert all(np.isfinite(c["stderr"]) for c in report["coefficients"].values())
    table = tomllib.loads(VALIDATION.read_text())["data"]
    table["files"] = [_moved(f) for f in table["files"]]
    fitted = vessel_of_argument(str(tmp_path / "out"))[1]
    berthing = data_of(table, VALIDATION.parent, fitted)
    calm = fitted._replace(c_x=0.0 * fitted.c_x, c_y=0.0 * fitted.c_y, c_n=0.0 * fitted.c_n)
    ours, start, no_wind = (
        summarise(predict_windows(v, berthing.model, berthing.train, 30.0, substeps=5))
        for v in (fitted, spec.vessel, calm)
    )
    # astern and at rest the model stays finite; the fit improves the yaw; the logged
    # wind explains part of the drift (without it the positions are worse)
    assert ours["diverged"] == 0 and ours["windows"] == start["windows"] > 40
    assert ours["nrmse"]["r"] < 0.9 * start["nrmse"]["r"]
    assert ours["position_error_m"]["median"] < 0.9 * no_wind["position_error_m"]["median"]
    assert ours["position_error_m"]["median"] < 1.0  # 30 s windows, a 3 m ship
    # the identified ship in the closed loop on its own propeller and rudder: on the
    # first leg the force reaching the hull is its fitted resistance at the speed
    _autopilot_holds_the_fitted_resistance(tmp_path / "out" / "vessel.toml", fitted)


def _autopilot_holds_the_fitted_resistance(vessel_file, fitted):
    from usvjax.config.scenario import parse_scenario
    from usvjax.experiments.path_run import run_path_following

    U = 0.4
    scenario = parse_scenario({
        "simulation": {"dt": 0.02},
        "vessel": {"file": str(vessel_file)},
        "trajectory": {"kind": "waypoints", "points": [[0.0, 0.0], [40.0, 0.0], [40.0, 30.0]],
                       "speed": U, "turn_radius": 15.0},
        "guidance": {"kind": "los", "lookahead": 12.0, "wn": 0.2},
        "actuators": {"propeller_rudder": {"n_max": 20.0}},
        "disturbance": {"dm": False, "ds": False},
    })  # fmt: skip
    entries, histories = run_path_following(scenario, quiet=True)
    t, _, _, tau = (np.asarray(x) for x in histories["los"])
    leg = (t > 10.0) & (t < 50.0)
    resistance = 0.5 * float(fitted.rho * fitted.L * fitted.d * fitted.R_0) * U**2
    np.testing.assert_allclose(tau[leg, 0], resistance, rtol=1e-6)
    assert not entries["los"]["diverged"]
