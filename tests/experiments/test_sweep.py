"""Monte-Carlo sweeps: reproducibility, sharding, resume, multi-process, summary, sensitivity."""

import json
import os
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import usvjax
from tests.compiles import compiles
from usvjax.experiments.sweep import SweepConfig, load_results, run_sweep, sensitivity
from usvjax.experiments.variation import VariationSpec, sample

SMALL = dict(trajectory="SET1", controllers=("C2", "C4"), n=20, chunk=8, dt=2e-3, t_final=1.0)
CLI_SMALL = [
    "sweep",
    "--trajectory",
    "SET1",
    "--controllers",
    "C2,C4",
    "--n",
    "20",
    "--chunk",
    "8",
    "--dt",
    "2e-3",
    "--t-final",
    "1.0",
    "--no-figures",
    "--no-sensitivity",
]


def _run(out, **kw):
    cfg = SweepConfig(**(SMALL | kw))
    summary = run_sweep(cfg, out, progress=False, figures=False, with_sensitivity=False)
    return cfg, summary, dict(np.load(Path(out) / "results.npz"))


def _assert_same_results(a, b, rtol=0.0):
    assert set(a) == set(b)
    for k in a:
        if rtol and np.issubdtype(a[k].dtype, np.floating):
            np.testing.assert_allclose(a[k], b[k], rtol=rtol, atol=0, err_msg=k)
        else:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)


def test_samples_reproducible_from_seed_and_index():
    spec = VariationSpec(0.2, nonlinear_damping=True)
    e0, ed0 = usvjax.initial_state("SET1")
    v = usvjax.cybership2()
    a = sample(spec, v, e0, ed0, seed=3, indices=np.arange(10))
    b = sample(spec, v, e0, ed0, seed=3, indices=np.array([7, 2]))
    np.testing.assert_array_equal(np.asarray(a.plant.m)[[7, 2]], b.plant.m)
    np.testing.assert_array_equal(np.asarray(a.dist.ds_phase)[[7, 2]], b.dist.ds_phase)
    c = sample(spec, v, e0, ed0, seed=4, indices=np.arange(10))
    assert not np.allclose(a.plant.m, c.plant.m)
    factors = np.asarray(a.plant.m) / float(v.m)
    assert np.all((factors >= 0.8) & (factors <= 1.2)) and np.ptp(factors) > 0.05
    assert np.all(np.asarray(a.plant.Y_vv) != 0)  # nonlinear damping switched on
    assert np.all(np.asarray(a.plant.Y_rdot) == 0)  # a zero nominal stays zero
    with pytest.raises(ValueError, match="seed must be <= 2147483647"):
        sample(spec, v, e0, ed0, seed=2**31, indices=np.arange(2))


def test_zero_variation_reproduces_nominal(tmp_path):
    _, _, res = _run(tmp_path, variation=VariationSpec(0.0))
    for c in ("C2", "C4"):
        nominal = usvjax.simulate(c, "SET1", dt=2e-3, t_final=1.0, history=False).metrics.miac
        np.testing.assert_allclose(res[f"{c}.miac"], np.tile(nominal, (20, 1)), rtol=1e-12)


def test_summary_percentiles_equal_numpy(tmp_path):
    _, summary, res = _run(tmp_path)
    for c in ("C2", "C4"):
        for j, a in enumerate(usvjax.AXES):
            v = res[f"{c}.miac"][:, j]
            s = summary["controllers"][c][a]
            np.testing.assert_allclose(
                [s["p50"], s["p90"], s["p99"]], np.percentile(v, [50, 90, 99]), rtol=1e-15
            )
            np.testing.assert_allclose(
                [s["mean"], s["std"], s["max"]], [v.mean(), v.std(), v.max()], rtol=1e-15
            )
        assert summary["controllers"][c]["n_diverged"] == 0
    assert res["C4.miac"].shape == (20, 3) and np.ptp(res["C4.miac"][:, 0]) > 0
    np.testing.assert_array_equal(res["index"], np.arange(20))


def test_resume_after_interrupt_equals_uninterrupted(tmp_path):
    _, _, full = _run(tmp_path / "a")
    b = tmp_path / "b"
    _run(b)
    # an interrupt after chunk 0: later chunks missing, a half-written temp file left over
    for name in ("chunk_00001.npz", "chunk_00002.npz", "results.npz"):
        (b / name).unlink()
    (b / ".chunk_00001.npz.tmp-999").write_bytes(b"partial")
    _, _, resumed = _run(b)
    _assert_same_results(full, resumed)


def test_other_sweep_in_folder_is_refused(tmp_path):
    _run(tmp_path)
    with pytest.raises(ValueError, match="holds another sweep.*seed"):
        _run(tmp_path, seed=1)


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(n=0), "positive"),
        (dict(chunk=-1), "chunk"),
        (dict(controllers=("C9",)), "unknown"),
        (dict(trajectory="SET7"), "unknown trajectory"),
    ],
)
def test_bad_sweep_config(tmp_path, kwargs, match):
    with pytest.raises(ValueError, match=match):
        SweepConfig(**(SMALL | kwargs)).validate()


@pytest.mark.parametrize("relative", [-0.1, 1.0, float("nan")])
def test_bad_variation(relative):
    with pytest.raises(ValueError, match="variation"):
        VariationSpec(relative)


def test_unwritable_folder_refused_before_compute(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(ValueError, match="cannot write"):
        run_sweep(SweepConfig(**SMALL), blocker / "out", progress=False)


def test_cli_rejects_bad_input_before_compute(tmp_path, capsys):
    from usvjax.cli import main

    assert main([*CLI_SMALL[:5], "--n", "0", "--out", str(tmp_path)]) == 2
    assert "positive" in capsys.readouterr().err
    assert main([*CLI_SMALL, "--variation", "1.5", "--out", str(tmp_path)]) == 2
    assert "[0, 1)" in capsys.readouterr().err
    assert not (tmp_path / "sweep.json").exists()


def _cli(args, env_extra=None, cwd=None):
    env = dict(os.environ, JAX_ENABLE_X64="1", **(env_extra or {}))
    return subprocess.Popen(
        [sys.executable, "-m", "usvjax", *args],
        env=env,
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_two_forced_host_devices_equal_one(tmp_path):
    _, _, single = _run(tmp_path / "one")
    proc = _cli(
        [*CLI_SMALL, "--out", str(tmp_path / "two"), "--json"],
        {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"},
    )
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    assert json.loads(stdout)["run"]["devices"] == 2
    # Samples and chunk assignment are bitwise identical; each device runs the same
    # per-chunk program (shard_map), yet XLA:CPU splits that program's loops over a
    # different number of threads per device, which moved one C4 value by 5e-14
    # relative. Hence 1e-12, not bitwise, for the rollout metrics.
    two = dict(np.load(tmp_path / "two" / "results.npz"))
    for k in single:
        if not k.startswith(("C2.", "C4.")):
            np.testing.assert_array_equal(single[k], two[k], err_msg=k)
    _assert_same_results(single, two, rtol=1e-12)


@pytest.mark.slow
def test_two_process_distributed_equals_one(tmp_path):
    _, _, single = _run(tmp_path / "one")
    port = _free_port()
    out = tmp_path / "dist"
    procs = [
        _cli(
            [
                *CLI_SMALL,
                "--out",
                str(out),
                "--coordinator",
                f"127.0.0.1:{port}",
                "--num-processes",
                "2",
                "--process-id",
                str(i),
                "--devices",  # one per process, as the bitwise comparison assumes
                "1",
            ]
        )
        for i in range(2)
    ]
    for p in procs:
        _, stderr = p.communicate(timeout=600)
        assert p.returncode == 0, stderr
    _assert_same_results(single, dict(np.load(out / "results.npz")))
    cfg = SweepConfig(**SMALL)
    _assert_same_results(single, load_results(out, cfg))


@pytest.mark.slow
def test_sensitivity_matches_finite_differences():
    cfg = SweepConfig(**(SMALL | dict(controllers=("C4",))))
    sens = sensitivity(cfg)["C4"]
    v = usvjax.cybership2()

    def miac(m):
        return np.asarray(
            usvjax.simulate(
                "C4",
                "SET1",
                dt=2e-3,
                t_final=1.0,
                history=False,
                plant=v._replace(m=np.float64(m)),
                model=v,
            ).metrics.miac
        )

    h = 1e-4 * float(v.m)
    fd = (miac(float(v.m) + h) - miac(float(v.m) - h)) / (2 * h)
    for j, a in enumerate(usvjax.AXES):
        np.testing.assert_allclose(sens[a]["gradient"]["m"], fd[j], rtol=1e-4)
        np.testing.assert_allclose(
            sens[a]["elasticity"]["m"], fd[j] * float(v.m) / sens[a]["miac"], rtol=1e-4
        )
    # the gains are arguments of its programs: others compile nothing and give their MIAC
    wide = SweepConfig(**(SMALL | dict(controllers=("C4",), gains={"C4": {"width": 5.0}})))
    found = {}
    assert compiles(lambda: found.setdefault("C4", sensitivity(wide)["C4"])["x"]["miac"]) == 0
    want = usvjax.simulate("C4", "SET1", gains=usvjax.smc_gains(width=5.0), dt=2e-3,
                           t_final=1.0, history=False).metrics.miac  # fmt: skip
    got = [found["C4"][a]["miac"] for a in usvjax.AXES]
    np.testing.assert_allclose(got, np.asarray(want), rtol=1e-12)
    assert got != [sens[a]["miac"] for a in usvjax.AXES]


@pytest.mark.slow
def test_sweep_cli_end_to_end_with_figures(tmp_path):
    proc = _cli(
        [
            "sweep",
            "--trajectory",
            "SET1",
            "--controllers",
            "C3",
            "--n",
            "12",
            "--chunk",
            "6",
            "--dt",
            "2e-3",
            "--t-final",
            "0.5",
            "--out",
            str(tmp_path),
            "--json",
        ]
    )
    stdout, stderr = proc.communicate(timeout=600)
    assert proc.returncode == 0, stderr
    summary = json.loads(stdout)
    assert set(summary["controllers"]) == {"C3"}
    assert "sensitivity" in summary and "ranking_check" in summary
    for name in (
        "miac_distributions.png",
        "miac_ecdf.png",
        "miac_vs_influential.png",
        "sensitivity.png",
        "summary.json",
        "results.npz",
        "sweep.json",
    ):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.slow
def test_sweep_uses_every_core_by_default(tmp_path):
    """No XLA_FLAGS: one CPU device per core; --devices N overrides; results agree."""
    args = [*CLI_SMALL[:5], "--n", "4", "--chunk", "2", "--t-final", "0.2", "--no-figures"]
    args += ["--no-sensitivity", "--json"]
    env = {"XLA_FLAGS": ""}
    runs = {}
    for devices in (None, 1):
        extra = [] if devices is None else ["--devices", str(devices)]
        proc = _cli([*args, *extra, "--out", str(tmp_path / str(devices))], env)
        stdout, stderr = proc.communicate(timeout=600)
        assert proc.returncode == 0, stderr
        runs[devices] = json.loads(stdout)
    assert runs[None]["run"]["devices"] == os.cpu_count()
    assert runs[1]["run"]["devices"] == 1
    for name in ("C2", "C4"):
        for axis in ("x", "y", "psi"):
            a, b = runs[None]["controllers"][name][axis], runs[1]["controllers"][name][axis]
            assert a["mean"] == pytest.approx(b["mean"], rel=1e-12)


def _mission(points):
    return {"trajectory": {"kind": "waypoints", "points": points, "speed": 1.5,
                           "turn_radius": 5.0},
            "simulation": {"dt": 2e-3, "t_final": 1.0}}  # fmt: skip


def test_a_moved_waypoint_reuses_the_sweep_program(tmp_path):
    from usvjax.experiments import sweep as sweep_module

    legs = [[0.0, 0.0], [30.0, 0.0], [30.0, 25.0]]
    kw = dict(controllers=("C2",), n=4, chunk=4, variation=VariationSpec(0.0))
    _run(tmp_path / "a", trajectory="SET2", file=_mission(legs), **kw)
    misses = sweep_module._runner.cache_info().misses
    moved = [[0.0, 0.0], [30.5, -1.0], [30.0, 25.0]]
    cfg, _, res = _run(tmp_path / "b", trajectory="SET2", file=_mission(moved), **kw)
    assert sweep_module._runner.cache_info().misses == misses  # the same chunk program
    # and its numbers are the moved path's: the nominal vessel on it, as simulate runs it
    path = usvjax.waypoint_trajectory(moved, 1.5, 5.0)
    nominal = usvjax.simulate("C2", path, dt=2e-3, t_final=1.0, history=False).metrics.miac
    np.testing.assert_allclose(res["C2.miac"], np.tile(nominal, (4, 1)), rtol=1e-12)
