"""``usvjax predict`` and the ``[data]`` table: the vessel that generated a clean log
predicts every window of it exactly, another does not; windows start every third of
their length; VESSEL is a preset, a file or an identify folder; bad input is refused in
one line before any work; another vessel's prediction compiles nothing."""

import json

import numpy as np
import pytest

import usvjax
from tests.compiles import compiles
from usvjax.cli import main
from usvjax.identification import Log, get_input_model, replay, write_log
from usvjax.identification.data import data_of
from usvjax.identification.predict import predict_windows, summarise
from usvjax.identification.spec import parse_spec

MODEL = get_input_model("otter_propellers")
START = usvjax.make_vessel("otter")
TRUE = START._replace(X_u=START.X_u * 1.3, N_r=START.N_r * 1.5)
STEP, N = 0.1, 201


def _clean(seed):
    rng = np.random.default_rng(seed)
    n = np.repeat(rng.uniform(20.0, 90.0, size=(N // 40 + 1, 2)), 40, axis=0)[:N]
    eta, nu = (np.asarray(a) for a in replay(TRUE, MODEL, n, np.zeros(3),
                                             np.array([1.0, 0.0, 0.0]), STEP, 10))  # fmt: skip
    return Log(STEP * np.arange(N), eta, nu, n, f"run{seed}")


@pytest.fixture(scope="module")
def logs():
    return [_clean(1), _clean(2)]


@pytest.fixture
def folder(tmp_path, logs):
    """Two logs, a [data] file naming them by a glob, and an identify-like output folder
    holding the generating vessel."""
    for log in logs:
        write_log(tmp_path / f"{log.name}.csv", log, ("port", "stbd"))
    (tmp_path / "data.toml").write_text(
        '[data]\nfiles = ["run*.csv"]\n[data.inputs]\nn1 = "port"\nn2 = "stbd"\n'
    )
    (tmp_path / "fit").mkdir()
    (tmp_path / "fit" / "vessel.toml").write_text(
        f'[vessel]\npreset = "otter"\nX_u = {float(TRUE.X_u)!r}\nN_r = {float(TRUE.N_r)!r}\n'
    )
    return tmp_path


def test_the_generating_vessel_predicts_its_clean_log_and_another_does_not(logs):
    p = predict_windows(TRUE, MODEL, logs, 5.0, substeps=10)
    # 51-sample windows every 17 samples of 201: starts 0, 17, ..., 136 in each run
    assert len(p.run) == 2 * len(range(0, N - 51 + 1, 17))
    assert p.t0[1] == pytest.approx(1.7)
    s = summarise(p)
    assert s["diverged"] == 0
    assert max(s["nrmse"].values()) < 1e-9 and s["position_error_m"]["p90"] < 1e-9
    found = {}

    def another():
        found["p"] = predict_windows(START, MODEL, logs, 5.0, substeps=10)
        return found["p"].nu

    assert compiles(another) == 0  # the vessel is an argument of the replay's program
    other = summarise(found["p"])
    assert other["nrmse"]["u"] > 0.05 and other["position_error_m"]["median"] > 0.1


def test_a_window_that_diverges_is_counted_not_averaged(logs):
    p = predict_windows(TRUE, MODEL, logs, 5.0, substeps=10)
    p = p._replace(
        finite=np.arange(len(p.run)) != 0,
        nrmse=np.where(np.arange(len(p.run))[:, None] == 0, np.nan, p.nrmse),
    )
    s = summarise(p)
    assert s["diverged"] == 1 and np.isfinite(s["nrmse"]["u"])


def test_predict_takes_a_folder_a_file_or_a_preset_and_prints_json_only(folder, capsys):
    data = str(folder / "data.toml")
    for vessel, near in ((folder / "fit", True), (folder / "fit" / "vessel.toml", True),
                         ("otter", False)):  # fmt: skip
        assert main(["predict", str(vessel), data, "--window", "5", "--json", "--no-cache"]) == 0
        s = json.loads(capsys.readouterr().out)
        assert s["windows"] == 2 * 9 and s["window_s"] == 5.0
        assert (s["position_error_m"]["median"] < 1e-6) is near
    out = folder / "out"
    assert main(["predict", str(folder / "fit"), data, "--window", "5", "--out", str(out),
                 "--no-cache"]) == 0  # fmt: skip
    written = json.loads((out / "predict.json").read_text())
    assert set(written["runs"]) == {"run1.csv", "run2.csv"}
    assert written["config"]["inputs"] == "otter_propellers" and written["config"]["window_s"] == 5
    assert (out / "predict.png").exists()


@pytest.mark.parametrize(
    ("data", "args", "message"),
    [
        ('[data]\nfiles = ["nope*.csv"]\n', [], "no file matches 'nope*.csv'"),
        ('[data]\nfiles = ["run*.csv"]\nwobble = 1\n', [], "unknown key(s) ['wobble']"),
        ('[data]\nfiles = ["run*.csv"]\n[data.inputs]\nn1 = "port"\n', [], "not one vessel's"),
        ('[data]\nfiles = ["run*.csv"]\n[data.inputs]\nn1 = "port"\nn2 = "stbd"\n',
         ["--window", "100"], "longer than every run"),
        ('[data]\nfiles = ["run*.csv"]\n[data.columns]\nq = "q"\n', [], "are not signals"),
        ("[simulation]\n", [], "no [data] table"),
    ],
)  # fmt: skip
def test_bad_data_is_refused_in_one_line_before_any_work(folder, capsys, data, args, message):
    (folder / "bad.toml").write_text(data)
    out = folder / "never"
    code = main(["predict", "otter", str(folder / "bad.toml"), "--out", str(out), "--no-cache",
                 *args])  # fmt: skip
    err = capsys.readouterr().err.strip()
    assert code == 2 and message in err and len(err.splitlines()) == 1, err
    assert not out.exists()


def test_a_vessel_folder_needs_its_vessel_file(folder, capsys):
    (folder / "empty").mkdir()
    assert main(["predict", str(folder / "empty"), str(folder / "data.toml"), "--no-cache"]) == 2
    assert "without vessel.toml" in capsys.readouterr().err


def test_the_data_table_splits_an_identify_spec_by_globs(folder):
    spec = {"vessel": {"preset": "otter"}, "identify": {"free": ["X_u"], "window": 2.0},
            "data": {"files": ["run*.csv"], "heldout": ["run2.csv"],
                     "inputs": {"n1": "port", "n2": "stbd"}}}  # fmt: skip
    s = parse_spec(spec, folder)
    assert [g.name for g in s.train] == ["run1.csv"] and [g.name for g in s.heldout] == ["run2.csv"]
    assert s.model.name == "otter_propellers"
    with pytest.raises(ValueError, match="names 'otter_propellers'"):
        parse_spec({**spec, "identify": {**spec["identify"], "inputs": "tau"}}, folder)
    with pytest.raises(ValueError, match=r"\[data.columns\] and \[data.inputs\]"):
        parse_spec({**spec, "identify": {**spec["identify"], "columns": {}}}, folder)
    part = data_of({**spec["data"], "start": 5.0, "stop": 10.0}, folder, START)
    assert part.train[0].t[0] == pytest.approx(5.0) and len(part.train[0].t) == 51
