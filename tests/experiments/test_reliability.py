"""Run folders never adopt stale state, no file runs code, every input is checked first.

One test (or more) per defect of the reliability review; the comment on each names it.
A tiny sweep and a tiny tuning run are made once per module and reused.
"""

import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tuning.loss import TuningSetup
from tuning.optimise import AdamConfig, adam_tune
from tuning.run import print_table, tune
from usvjax.cli import main
from usvjax.config.gains import load_gain_overrides, validate_gain_overrides
from usvjax.experiments.runfiles import atomic_write, dumps, json_safe, read_npz
from usvjax.experiments.sweep import SweepConfig, run_sweep
from usvjax.simulation.modes import as_mode

# the programs of tests/experiments/test_sweep.py and tests/tuning/test_tuning.py (the
# compilation cache then shares them): C2 on SET1, dt = 2e-3, 1 s, chunks of 8
SWEEP = ["sweep", "--trajectory", "SET1", "--controllers", "C2", "--n", "16", "--chunk", "8"]
SWEEP += ["--dt", "2e-3", "--t-final", "1.0", "--no-figures", "--no-sensitivity"]
TUNE = ["--iters", "2", "--batch", "2", "--heldout", "2", "--t-final", "1.0", "--no-figures"]


def _strict_loads(text):
    def refuse(token):
        raise AssertionError(f"non-standard JSON token {token}")

    return json.loads(text, parse_constant=refuse)


def _temporaries(folder: Path):
    return sorted(p.name for p in folder.rglob("*") if ".tmp-" in p.name)


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sweep") / "s"
    assert main([*SWEEP, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def tune_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("tune") / "t"
    assert main(["tune", "--controller", "C2", *TUNE, "--out", str(out), "--json"]) == 0
    return out


def _err(capsys):
    err = capsys.readouterr().err
    assert "Traceback" not in err
    return err


# 1. tuning resumes a checkpoint made under other arguments
@pytest.mark.parametrize(
    "change,key",
    [
        (["--controller", "C1"], "controller"),
        (["--controller", "C2", "--seed", "7"], "seed"),
        (["--controller", "C2", "--trajectory", "SET2"], "scenario.trajectory"),
        (["--controller", "C2", "--lr", "0.1"], "lr"),
        (["--controller", "C2", "--gains-to-tune", "Kp"], "tuned"),
    ],
)
def test_tuning_refuses_a_folder_of_other_arguments(tune_dir, capsys, change, key):
    before = (tune_dir / "gains.json").read_text()
    assert main(["tune", *change, *TUNE, "--out", str(tune_dir)]) == 2
    assert key in _err(capsys)
    assert (tune_dir / "gains.json").read_text() == before


def test_tuning_resumes_its_own_run(tune_dir, capsys):
    history = json.loads((tune_dir / "history.json").read_text())
    assert main(["tune", "--controller", "C2", *TUNE, "--out", str(tune_dir)]) == 0
    # the finished checkpoint is adopted: no new iteration, the same iterates
    assert (
        json.loads((tune_dir / "history.json").read_text())["adam"]["loss"]
        == (history["adam"]["loss"])
    )
    assert "diverged held-out vessels 0/2" in capsys.readouterr().out  # 15.


# 2. the tuning checkpoint was a pickle
def test_no_pickle_in_the_package():
    root = Path(usvjax.__file__).parent.parent
    for src in [*root.joinpath("usvjax").rglob("*.py"), *root.joinpath("tuning").rglob("*.py")]:
        text = src.read_text()
        assert "import pickle" not in text and "allow_pickle=True" not in text, src


class _Payload:
    def __reduce__(self):
        return (os.system, (f"touch {_Payload.marker}",))


def _toy_loss(theta):
    return jnp.sum((theta - 1.0) ** 2), None


def test_crafted_checkpoint_runs_no_code(tmp_path, capsys):
    _Payload.marker = tmp_path / "pwned"
    state = tmp_path / "adam_state.npz"
    np.savez(state, theta=np.zeros(2), opt=np.array([_Payload()], dtype=object))
    pickle.dumps(_Payload())  # the payload is real: unpickling it would run the command
    hist = adam_tune(_toy_loss, jnp.zeros(2), AdamConfig(iters=2), 1, state_path=state)
    assert not _Payload.marker.exists()
    assert "cannot read" in capsys.readouterr().err and len(hist.loss) == 2


def test_checkpoint_of_other_configuration_is_refused(tmp_path):
    state = tmp_path / "adam_state.npz"
    cfg = AdamConfig(iters=3, checkpoint_every=1)
    adam_tune(_toy_loss, jnp.zeros(2), cfg, 1, state_path=state, manifest={"lr": 1}, stop_after=1)
    with pytest.raises(ValueError, match="another tuning run.*lr"):
        adam_tune(_toy_loss, jnp.zeros(2), cfg, 1, state_path=state, manifest={"lr": 2})
    resumed = adam_tune(_toy_loss, jnp.zeros(2), cfg, 1, state_path=state, manifest={"lr": 1})
    assert resumed.iteration == [0, 1, 2]


# 3. a sweep adopted chunk files of another configuration
def test_sweep_refuses_chunks_of_another_configuration(sweep_dir, capsys):
    (sweep_dir / "sweep.json").unlink()
    try:
        assert main([*SWEEP, "--seed", "1", "--out", str(sweep_dir)]) == 2
        assert "chunk_00000.npz belongs to another sweep (different seed)" in _err(capsys)
        assert main([*SWEEP, "--variation", "0.1", "--out", str(sweep_dir)]) == 2
        assert "variation.relative" in _err(capsys)
    finally:
        assert main([*SWEEP, "--out", str(sweep_dir)]) == 0  # its own chunks: resumed


def test_every_chunk_carries_the_configuration(sweep_dir):
    manifest = json.loads((sweep_dir / "sweep.json").read_text())
    chunk = read_npz(sweep_dir / "chunk_00001.npz")
    assert json.loads(str(chunk["__config__"])) == manifest
    assert manifest["dtype"] == "float64" and manifest["usvjax_version"] == usvjax.__version__
    assert manifest["resolved_gains"]["C2"]["Kp"] == [100.0, 100.0, 100.0]


# 4. sweeps and tuning skipped the step-size check
def test_sweep_and_tune_check_the_step_size(tmp_path, capsys):
    assert main([*SWEEP, "--dt", "0.1", "--out", str(tmp_path / "s")]) == 2
    assert "outside RK4's stability region" in _err(capsys)
    args = ["tune", "--controller", "C4", "--mode", "continuous", "--dt", "0.01", *TUNE[:6]]
    assert main([*args, "--out", str(tmp_path / "t")]) == 2
    assert "dt must be <=" in _err(capsys)
    assert not any(tmp_path.iterdir())


# 5. unknown controller labels in a gains file were ignored
def test_gain_labels_are_checked_and_canonical():
    assert validate_gain_overrides({"c2": {"Kp": 50}}) == {"C2": {"Kp": 50.0}}
    with pytest.raises(ValueError, match="unknown controller 'C9'"):
        validate_gain_overrides({"c2": {"Kp": 50}, "C9": {"anything": "goes"}})
    with pytest.raises(ValueError, match="twice"):
        validate_gain_overrides({"c2": {"Kp": 50}, "C2": {"Kp": 60}})


def test_lower_case_label_changes_the_result(tmp_path):
    base = usvjax.simulate("C2", "SET1", t_final=0.5, history=False).metrics.miac
    overrides = load_gain_overrides('{"c2": {"Kp": 20}}')
    g = usvjax.pid_gains(**overrides["C2"])
    tuned = usvjax.simulate("C2", "SET1", gains=g, t_final=0.5, history=False).metrics.miac
    assert not np.allclose(base, tuned)


# 6. bad gain values gave tracebacks or passed silently
@pytest.mark.parametrize(
    "gains,match",
    [
        ({"C2": {"Kpp": 1}}, r"unknown gain\(s\) \['Kpp'\] for C2"),
        ({"C2": {"Kp": 10**400}}, "C2.Kp is too large"),
        ({"C2": {"Kp": {"a": 1}}}, "C2.Kp must be a number"),
        ({"C2": {"Kp": "50"}}, "C2.Kp must be a number"),
        ({"C2": {"Kp": True}}, "C2.Kp must be a number"),
        ({"C2": {"Kp": [1, 2]}}, "gains of C2"),
        ({"C4": {"Kv": -100}}, "Kv .* must be > 0"),
        ({"C4": {"K": 0}}, "K .* must be > 0"),
        ({"C4": {"xi": -5}}, "xi .* must be >= 0"),
        ({"C4": {"H": -0.1}}, "H .* must be > 0"),
        ({"C1": {"u0": -3}}, "u0 .* must be > 0"),
        ({"C2": []}, "must be an object"),
        ([], "must map controller labels"),
    ],
)
def test_bad_gain_values_are_one_line_errors(gains, match):
    with pytest.raises(ValueError, match=match):
        validate_gain_overrides(gains)


def test_gain_json_with_nan_token_is_refused():
    with pytest.raises(ValueError, match="NaN"):
        load_gain_overrides('{"C2": {"Kp": NaN}}')


# 7. checks ran after the output folder was written
@pytest.mark.parametrize(
    "extra,match",
    [
        (["--mode", "sampled", "--dt", "0.01", "--ts", "0.015"], "whole multiple"),
        (["--seed", "18446744073709551616"], "seed must be <="),
        (["--seed", "-1"], "seed must be >= 0"),
    ],
)
def test_sweep_refuses_before_writing(tmp_path, capsys, extra, match):
    out = tmp_path / "s"
    assert main([*SWEEP, *extra, "--out", str(out)]) == 2
    assert match in _err(capsys)
    assert not out.exists()


# 8. VariationSpec accepted NaN, negative and infinite scales
@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(dm_scale=float("nan")), "dm_scale"),
        (dict(dm_scale=-1.0), "dm_scale"),
        (dict(ds_scale=float("inf")), "ds_scale"),
        (dict(ds_scale_spread=float("nan")), "ds_scale_spread"),
        (dict(eta0_offset=(0.0, -1.0, 0.0)), "eta0_offset"),
        (dict(eta0_offset=(0.0, "a", 0.0)), "eta0_offset"),
        (dict(dm="yes"), "dm must be True or False"),
        (dict(per_coefficient={"m": float("nan")}), "spread of m"),
    ],
)
def test_variation_spec_refuses_bad_scales(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.VariationSpec(**kwargs)


def test_cli_nan_scale_refused_before_compute(tmp_path, capsys):
    assert main([*SWEEP, "--dm-scale", "nan", "--out", str(tmp_path / "s")]) == 2
    assert "dm_scale" in _err(capsys) and not (tmp_path / "s").exists()


# 9. a truncated chunk or checkpoint gave a traceback and was never recomputed
def test_truncated_chunk_is_named_and_recomputed(sweep_dir, capsys):
    chunk = sweep_dir / "chunk_00001.npz"
    good = read_npz(chunk)
    chunk.write_bytes(chunk.read_bytes()[:100])
    assert main([*SWEEP, "--out", str(sweep_dir)]) == 0
    assert f"cannot read '{chunk}'" in _err(capsys)
    again = read_npz(chunk)
    for k in good:
        np.testing.assert_array_equal(good[k], again[k], err_msg=k)


def test_truncated_checkpoint_is_named_and_restarted(tmp_path, capsys):
    state = tmp_path / "adam_state.npz"
    cfg = AdamConfig(iters=3, checkpoint_every=1)
    adam_tune(_toy_loss, jnp.zeros(2), cfg, 1, state_path=state, stop_after=2)
    state.write_bytes(state.read_bytes()[:50])
    hist = adam_tune(_toy_loss, jnp.zeros(2), cfg, 1, state_path=state)
    assert f"cannot read '{state}'" in capsys.readouterr().err
    assert hist.iteration == [0, 1, 2]


# 10. bare NaN tokens in JSON
def test_diverged_sweep_prints_strict_json(tmp_path, capsys):
    args = [*SWEEP, "--gains", '{"C2": {"Kd": -1e5}}', "--json", "--out", str(tmp_path / "s")]
    assert main(args) == 0
    summary = _strict_loads(capsys.readouterr().out)
    assert summary["controllers"]["C2"]["n_diverged"] == 16
    assert summary["controllers"]["C2"]["x"]["mean"] is None
    _strict_loads((tmp_path / "s" / "summary.json").read_text())


def test_json_safe_and_dumps():
    data = {"a": float("nan"), "b": [np.float64("inf"), 1.5], "c": np.array([1.0, np.nan])}
    assert json_safe(data) == {"a": None, "b": [None, 1.5], "c": [1.0, None]}
    assert _strict_loads(dumps(data)) == {"a": None, "b": [None, 1.5], "c": [1.0, None]}
    with pytest.raises(TypeError):
        dumps({"x": object()})


# 11. usvjax bench --json printed a markdown table before the JSON
def test_bench_json_prints_json_only(monkeypatch, capsys):
    from usvjax.cli import bench

    row = {
        "controller": "C2", "dtype": "float64", "devices": 1, "batch": 1, "compile_s": 1.0,
        "run_s": 1.0, "rollout_steps_per_s": 1e6,
    }  # fmt: skip
    monkeypatch.setattr(
        bench, "throughput", lambda *a, **k: [dict(row), dict(row, controller="C4")]
    )
    cost = {"flops_per_step": 1.0, "transcendentals_per_step": 0.0}
    cost |= {"batched_flops_per_step": 1.0, "batched_transcendentals_per_step": 0.0}
    monkeypatch.setattr(bench, "cost_per_step", lambda c, dt: dict(cost, controller=c))
    monkeypatch.setattr(bench, "nominal_peak_flops", lambda: {"peak_flops": 1e9})
    bench.main(["--json", "--quick"])
    captured = capsys.readouterr()
    report = _strict_loads(captured.out)
    assert report["throughput"][0]["rollout_steps_per_s"] == 1e6
    assert report["cost"][0]["fraction_of_peak"] == pytest.approx(1e-3)
    assert "| controller |" in captured.err


# 12. float32 ran silently from Python; sweep.json recorded no dtype. C1-C4 are accurate in
# float32 (error coordinates, test_float32.py); a controller that declares itself not
# (float32_ok false) is refused by every entry point.
_FLOAT32 = """
import sys, tempfile
import usvjax
from tuning.run import tune
from usvjax.experiments.sweep import SweepConfig, run_sweep
usvjax.register_controller(usvjax.ASMC.replace(name="C4F64", float32_ok=False))
for call in (
    lambda: usvjax.make_rollout("C4F64", "SET1", t_final=0.1),
    lambda: run_sweep(SweepConfig(controllers=("C4F64",), n=1, t_final=0.1), tempfile.mkdtemp()),
    lambda: tune("C4F64", iters=1, batch=1, heldout=1, out=None),
    lambda: usvjax.make_rollout("C4", "SET1", t_final=0.1),
):
    try:
        call()
        print("ran")
    except ValueError as err:
        print(str(err).split(":")[0])
print(SweepConfig(controllers=("C2",), n=1, t_final=0.1).validate().manifest()["dtype"])
"""


def test_float32_refused_where_declared_inaccurate_and_recorded():
    env = {k: v for k, v in os.environ.items() if k != "JAX_ENABLE_X64"}
    proc = subprocess.run(
        [sys.executable, "-c", _FLOAT32], capture_output=True, text=True, env=env, check=True
    )
    lines = proc.stdout.split("\n")
    assert lines[:3] == ["float32 is refused for C4F64"] * 3
    assert lines[3:5] == ["ran", "float32"]


# 13. tuning options were not validated
@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(effort_weight=float("nan")), "effort_weight must be finite"),
        (dict(effort_weight=-1.0), "effort_weight must be >= 0"),
        (dict(cvar=0.0), "cvar"),
        (dict(cvar=float("nan")), "cvar"),
        (dict(lr=-0.1), "lr"),
        (dict(iters=0), "iters"),
        (dict(iters=2.5), "iters"),
        (dict(batch=True), "batch"),
        (dict(seed=2**31 - 5000), "held-out seed"),
        (dict(method="newton"), "method"),
    ],
)
def test_tune_options_checked_before_work(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        tune("C2", **({"iters": 2, "batch": 2, "heldout": 2, "out": tmp_path / "t"} | kwargs))
    assert not (tmp_path / "t").exists()


# 14. horizons were rounded silently; dt = 1e-300 overflowed
@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(t_final=0.5005), "not a whole number of steps of dt"),
        (dict(mode="sampled", ts=0.01, t_final=0.505), "not a whole number of steps of ts"),
        (dict(dt=1e-300, t_final=1.0), "more than the 1e\\+08"),
    ],
)
def test_horizon_and_step_count_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.make_rollout("C2", "SET1", **kwargs)
    # a configuration holds the mode object
    grid = {k: v for k, v in kwargs.items() if k not in ("mode", "ts")}
    grid["mode"] = as_mode(kwargs.get("mode", "continuous"), kwargs.get("ts"))
    with pytest.raises(ValueError, match=match):
        SweepConfig(controllers=("C2",), n=1, **grid).validate()
    with pytest.raises(ValueError, match=match):
        TuningSetup(**grid).validate()


def test_trajectory_horizon_is_rounded_to_the_grid_as_designed():
    rollout = usvjax.make_rollout("C2", "SET2", dt=1e-3)  # T6 = 40 + 10 pi, no multiple
    assert rollout.n_steps == round((40 + 10 * np.pi) / 1e-3)


# 15. tuning tables hid how many held-out vessels diverged
def test_tuning_table_shows_diverged_counts(capsys):
    before = {"miac": [1.0, 1.0, 1.0], "effort": [1.0, 1.0, 1.0], "n_diverged": 0, "n": 4}
    after = {"miac": [None] * 3, "effort": [None] * 3, "n_diverged": 4, "n": 4}
    result = {
        "iterations": 2, "rollouts": 4, "wall_s": 1.0, "heldout_loss_initial": 3.0,
        "heldout_loss_final": None, "heldout_before": before, "heldout_after": after,
        "miac_change_percent": [None] * 3, "effort_change_percent": [None] * 3,
    }  # fmt: skip
    print_table({"controller": "C2", "results": {"adam": result}})
    out = capsys.readouterr().out
    assert "0/4 (paper gains), 4/4 (tuned)" in out and "n/a" in out


# 16. non-atomic result files; temporaries never cleaned
def test_failed_write_keeps_the_old_file_and_no_temporary(tmp_path):
    target = tmp_path / "f.json"
    atomic_write(target, "old")

    def broken(fh):
        fh.write(b"half")
        raise OSError("disk full")

    with pytest.raises(OSError):
        atomic_write(target, writer=broken)
    assert target.read_text() == "old" and _temporaries(tmp_path) == []


def test_run_folders_hold_no_temporaries(sweep_dir, tune_dir):
    (sweep_dir / ".chunk_00000.npz.tmp-999999999").write_bytes(b"left by a killed run")
    assert main([*SWEEP, "--out", str(sweep_dir)]) == 0
    assert _temporaries(sweep_dir) == [] and _temporaries(tune_dir) == []


# 17. --n 8 with the default chunk ran 1,024 rollouts per controller
def test_chunk_never_exceeds_n(tmp_path):
    cfg = SweepConfig(controllers=("C2",), n=3, chunk=1024, t_final=0.5, trajectory="SET1")
    assert cfg.validate().chunk == 3
    summary = run_sweep(cfg, tmp_path, progress=False, figures=False, with_sensitivity=False)
    assert summary["run"]["rollouts_this_run"] == 3
    assert summary["controllers"]["C2"]["n"] == 3


def test_default_chunk_keeps_every_device_busy():
    from usvjax.experiments.sweep import default_chunk

    assert default_chunk(8, 2) == 4 and default_chunk(7, 2) == 4 and default_chunk(1, 16) == 1
    assert default_chunk(10_000, 2) == 1024 and default_chunk(1500, 2) == 750


# Every public entry point, fed bad values of every kind: a ValueError naming the
# field, raised before anything is compiled.
_COMPILES: list[str] = []


def _listener(event, duration, **kw):
    if event == "/jax/core/compile/backend_compile_duration":
        _COMPILES.append(kw.get("fun_name", "?"))


import jax  # noqa: E402

jax.monitoring.register_event_duration_secs_listener(_listener)

NAN, INF = float("nan"), float("inf")
NOT_REAL = ["1", True, None, [1.0, 2.0], {"a": 1}, 10**400]
NOT_FINITE = [NAN, INF, -INF]
NOT_POSITIVE = [0.0, -1.0, -1e-300]
NOT_INT = [2.5, "3", True, None, NAN]


def _tune(**kw):
    return tune("C2", **({"iters": 1, "batch": 1, "heldout": 1, "out": None} | kw))


def _sweep(**kw):
    return SweepConfig(**({"controllers": ("C2",), "n": 1, "t_final": 0.1} | kw)).validate()


ENTRY_POINTS = {
    "simulate.dt": (lambda v: usvjax.simulate("C2", dt=v, t_final=0.1), "dt",
                    NOT_REAL + NOT_FINITE + NOT_POSITIVE),
    "simulate.t_final": (lambda v: usvjax.simulate("C2", t_final=v), "t_final",
                         ["1", True, [1.0, 2.0], 10**400] + NOT_FINITE + NOT_POSITIVE),
    "simulate.ts": (lambda v: usvjax.simulate("C2", mode="sampled", ts=v, t_final=0.1), "ts",
                    ["1", True, [1.0]] + NOT_FINITE + NOT_POSITIVE),
    "simulate.eta0": (lambda v: usvjax.simulate("C2", eta0=v, t_final=0.1), "eta0",
                      [[NAN, 0.0, 0.0], [INF] * 3, [1.0, 2.0], 1.0]),
    "make_rollout.dt": (lambda v: usvjax.make_rollout("C4", "SET1", dt=v), "dt",
                        NOT_REAL + NOT_FINITE + NOT_POSITIVE),
    "make_rollout.divergence_threshold": (
        lambda v: usvjax.make_rollout("C2", "SET1", divergence_threshold=v),
        "divergence_threshold", NOT_REAL + NOT_FINITE + NOT_POSITIVE),
    "make_rollout.abs_smoothing": (
        lambda v: usvjax.make_rollout("C2", "SET1", abs_smoothing=v), "abs_smoothing",
        [[1.0, NAN, 1.0], [0.0, 1.0, 1.0], [1.0, 1.0], "abc", 1.0]),
    "SweepConfig.n": (lambda v: _sweep(n=v), "n", NOT_INT + [0, -3, 10**400]),
    "SweepConfig.chunk": (lambda v: _sweep(chunk=v), "chunk",
                          [2.5, "3", True, NAN, 0, -1, 10**9]),
    "SweepConfig.seed": (lambda v: _sweep(seed=v), "seed", NOT_INT + [-1, 2**31, 10**400]),
    "SweepConfig.dt": (lambda v: _sweep(dt=v), "dt", NOT_REAL + NOT_FINITE + NOT_POSITIVE),
    "SweepConfig.t_final": (lambda v: _sweep(t_final=v), "t_final",
                            ["1", True, [1.0, 2.0], 10**400] + NOT_FINITE + NOT_POSITIVE),
    "VariationSpec.relative": (lambda v: usvjax.VariationSpec(v), "variation",
                               NOT_REAL + NOT_FINITE + [-0.1, 1.0, 5.0]),
    "VariationSpec.ds_scale": (lambda v: usvjax.VariationSpec(ds_scale=v), "ds_scale",
                               NOT_REAL + NOT_FINITE + [-1.0]),
    "VariationSpec.dm_scale": (lambda v: usvjax.VariationSpec(dm_scale=v), "dm_scale",
                               NOT_REAL + NOT_FINITE + [-1.0]),
    "tune.batch": (lambda v: _tune(batch=v), "batch", NOT_INT + [0, 10**400]),
    "tune.heldout": (lambda v: _tune(heldout=v), "heldout", NOT_INT + [0, -2]),
    "tune.iters": (lambda v: _tune(iters=v), "iters", NOT_INT + [0, 10**400]),
    "tune.seed": (lambda v: _tune(seed=v), "seed", NOT_INT + [-1, 10**400]),
    "tune.lr": (lambda v: _tune(lr=v), "lr", NOT_REAL + NOT_FINITE + NOT_POSITIVE),
    "tune.effort_weight": (lambda v: _tune(effort_weight=v), "effort_weight",
                           NOT_REAL + NOT_FINITE + [-1.0]),
    "smc_gains.Kv": (lambda v: usvjax.smc_gains(Kv=v), "Kv",
                     ["1", None, {"a": 1}, 10**400] + NOT_FINITE + NOT_POSITIVE),
    "smc_gains.xi": (lambda v: usvjax.smc_gains(xi=v), "xi", ["x", 10**400, NAN, -5.0]),
    "smc_gains.Delta": (lambda v: usvjax.smc_gains(Delta=v), "Delta",
                        ["x", 10**400] + NOT_FINITE + NOT_POSITIVE),
    "pid_gains.Kp": (lambda v: usvjax.pid_gains(Kp=v), "Kp", ["x", None, 10**400] + NOT_FINITE),
    "linear_gains.u0": (lambda v: usvjax.linear_gains(u0=v), "u0",
                        ["x", 10**400] + NOT_FINITE + NOT_POSITIVE),
    "make_vessel.m": (lambda v: usvjax.make_vessel(m=v), "m",
                      ["x", None, 10**400] + NOT_FINITE + NOT_POSITIVE),
    "disturbance.dm": (lambda v: usvjax.disturbance(dm=v), "dm", ["x", 10**400] + NOT_FINITE),
}  # fmt: skip

CASES = [(k, i) for k, (_, _, values) in ENTRY_POINTS.items() for i in range(len(values))]


@pytest.fixture(scope="module")
def warm_factories():
    """Run the factories' eager jnp ops once, so a later compile can only be real work."""
    usvjax.smc_gains(), usvjax.pid_gains(), usvjax.linear_gains(), usvjax.make_vessel()
    usvjax.disturbance(), usvjax.initial_state("SET1"), usvjax.VariationSpec()


@pytest.mark.parametrize("entry,index", CASES, ids=[f"{k}-{i}" for k, i in CASES])
def test_every_entry_point_refuses_bad_values_before_compiling(warm_factories, entry, index):
    call, field, values = ENTRY_POINTS[entry]
    value = values[index]
    _COMPILES.clear()
    with pytest.raises(ValueError) as info:
        call(value)
    message = str(info.value)
    assert field in message and "\n" not in message, message
    assert _COMPILES == [], f"{entry}={value!r} compiled {_COMPILES} before refusing"
