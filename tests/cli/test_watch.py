"""`usvjax run FILE --watch`: a run per change of the file, an edited value on the
programs already compiled, a bad edit reported in one line with the results left as
they were, and Ctrl-C a clean stop."""

import json

import pytest

from tests.compiles import compiled
from tests.missions import MISSION
from usvjax.cli import main
from usvjax.cli.watch import watch, watch_scenario, watched_files

pytestmark = pytest.mark.usefixtures("no_stored_results")  # conftest.py: counts below


class _Editor:
    """A ``sleep`` for :func:`watch` that saves the next edit of ``path`` at the first
    look after each run, as a user would."""

    def __init__(self, path, texts):
        self.path, self.texts, self.looks = path, list(texts), 0

    def __call__(self, seconds):
        self.looks += 1
        if self.looks % 2 == 1 and self.texts:  # a look, then the look that confirms it
            self.path.write_text(self.texts.pop(0))


def test_watch_runs_once_per_change_and_waits_for_a_file_to_settle(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("a = 1")
    seen = []

    def action():
        seen.append(path.read_text())

    looks = iter(["a = 2", None, None, "a = 3", "a = 3 ", None, None])

    def sleep(seconds):
        text = next(looks)
        if text is not None:
            path.write_text(text)

    assert watch(lambda: (path,), action, runs=3, sleep=sleep) == 3
    # "a = 3" was rewritten before its confirming look: it ran once, as "a = 3 "
    assert seen == ["a = 1", "a = 2", "a = 3 "]


def test_watch_reports_a_bad_run_in_one_line_and_goes_on(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("0")
    calls = []

    def action():
        calls.append(path.read_text())
        if len(calls) == 2:
            raise ValueError("[gains.C2] Kd must be > 0")

    editor = _Editor(path, ["1", "2"])
    assert watch(lambda: (path,), action, runs=3, sleep=editor) == 3
    assert calls == ["0", "1", "2"]
    assert capsys.readouterr().err == "usvjax run: error: [gains.C2] Kd must be > 0\n"


def test_watched_files_are_the_scenario_and_the_files_it_names(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text('[vessel]\nfile = "hull.toml"\n[replay]\nlog = "logs/run.csv"\n')
    assert watched_files(path) == (path, tmp_path / "hull.toml", tmp_path / "logs/run.csv")
    path.write_text("[vessel\n")  # invalid: its run says why
    assert watched_files(path) == (path,)


def test_an_edited_value_reruns_on_the_programs_compiled_and_a_bad_edit_writes_nothing(
    tmp_path, capsys
):
    path, out = tmp_path / "s.toml", tmp_path / "out"
    path.write_text(MISSION)
    kd45 = MISSION.replace("Kd = 40.0", "Kd = 45.0")
    bad = MISSION.replace("Kd = 40.0", 'Kd = "fast"')
    metrics, compiles = [], []
    editor = _Editor(path, [kd45, bad])

    def sleep(seconds):
        if editor.looks % 2 == 0:  # after a run: what it wrote, and what it compiled
            metrics.append(json.loads((out / "metrics.json").read_text())["C2"]["miac"])
            compiles.append(compiled())
        editor(seconds)

    watch_scenario(path, out, figures=False, runs=3, sleep=sleep)
    metrics.append(json.loads((out / "metrics.json").read_text())["C2"]["miac"])
    compiles.append(compiled())
    assert compiles[1] - compiles[0] == 0  # Kd 40 -> 45: no program compiled again
    assert metrics[1] != metrics[0]  # ... and the run was the edited file's
    assert metrics[2] == metrics[1]  # the bad edit wrote nothing
    err = capsys.readouterr().err
    assert "usvjax run: error: " in err and "Kd" in err
    assert err.count("for this edit") == 1  # the first run counts from the start
    fresh = tmp_path / "fresh"
    (tmp_path / "k.toml").write_text(kd45)
    assert main(["run", str(tmp_path / "k.toml"), "--out", str(fresh), "--no-figures"]) == 0
    assert json.loads((fresh / "metrics.json").read_text())["C2"]["miac"] == metrics[1]


def test_an_edit_of_the_dtype_is_refused_and_writes_nothing(tmp_path, capsys):
    path, out = tmp_path / "s.toml", tmp_path / "out"
    path.write_text(MISSION)
    f32 = MISSION.replace("[simulation]\n", '[simulation]\ndtype = "float32"\n')
    watch_scenario(path, out, figures=False, runs=2, sleep=_Editor(path, [f32]))
    err = capsys.readouterr().err
    assert "usvjax run: error: [simulation] dtype is 'float32' now" in err
    assert json.loads((out / "scenario.json").read_text())["dtype"] == "float64"


def test_ctrl_c_stops_the_watch_and_json_is_refused(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(MISSION)

    def interrupt(seconds):
        raise KeyboardInterrupt

    assert watch_scenario(path, tmp_path / "o", figures=False, sleep=interrupt) == 0
    assert capsys.readouterr().err.endswith("stopped\n")
    argv = ["run", str(path), "--watch", "--json", "--out", str(tmp_path / "j")]
    assert main(argv) == 2
    assert "--watch" in capsys.readouterr().err and not (tmp_path / "j").exists()


@pytest.mark.parametrize("text", ["[simulation\n", MISSION.replace("Kd = 40.0", 'Kd = "fast"')])
def test_a_bad_file_at_the_start_is_an_error_as_without_watch(tmp_path, capsys, text):
    path = tmp_path / "s.toml"
    path.write_text(text)
    assert main(["run", str(path), "--watch", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("usvjax run: error: ")
    assert not (tmp_path / "o").exists()
