"""A sweep of a path-following scenario (usvjax/experiments/path_sweep.py): every law on
every sampled vessel; with no variation it is `usvjax run`'s mission; ILOS removes the offset plain
LOS keeps in a current on every vessel; resumable, and refusing what does not apply."""

import json
from pathlib import Path

import numpy as np
import pytest

from tests.compiles import compiles
from tests.missions import otter_mission
from usvjax.cli import main
from usvjax.config.scenario import parse_scenario
from usvjax.elements.sea_variation import SeaVariation
from usvjax.experiments.path_run import run_path_following
from usvjax.experiments.path_sweep import PathSweepConfig, run_path_sweep
from usvjax.experiments.variation import VariationSpec

MISSION = otter_mission([[0.0, 0.0], [20.0, 0.0], [20.0, 40.0]], 60.0)
KVLCC2 = Path(__file__).resolve().parents[2] / "scenarios" / "kvlcc2_rudder.toml"
CURRENT = "\n[environment.current]\nspeed = 0.2\ndirection_deg = 90.0\n"


def _file(text):
    import tomllib

    return tomllib.loads(text)


def test_without_variation_each_sample_is_the_single_run(tmp_path):
    file = _file(MISSION + CURRENT)
    cfg = PathSweepConfig(file=file, n=2, variation=VariationSpec(0.0))
    summary = run_path_sweep(cfg, tmp_path / "s", progress=False, figures=False)
    single, _ = run_path_following(parse_scenario(file), quiet=True)
    results = np.load(tmp_path / "s" / "results.npz")
    for kind in ("los", "ilos"):
        for f in ("mean_abs_cross_track", "final_abs_cross_track", "max_abs_cross_track"):
            # the current goes through (V, beta) -> v_c -> (V, beta): equal to rounding
            np.testing.assert_allclose(results[f"{kind}.{f}"], single[kind][f], rtol=1e-9)
        assert summary["guidance"][kind]["n_diverged"] == 0


def test_a_moved_waypoint_and_another_lookahead_compile_nothing(tmp_path):
    """The path, the guidance numbers, the model and the file's sea are arguments of the
    sweep's programs: after one sweep, another of a moved waypoint (as many legs, the same
    horizon) and another lookahead compiles nothing and runs that file's mission."""
    first = PathSweepConfig(file=_file(MISSION + CURRENT), n=2, variation=VariationSpec(0.0))
    run_path_sweep(first, tmp_path / "a", progress=False, figures=False)
    moved = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 40.0]], 60.0) + CURRENT
    moved = moved.replace("lookahead = 5.0", "lookahead = 7.0")
    cfg = PathSweepConfig(file=_file(moved), n=2, variation=VariationSpec(0.0))
    assert compiles(lambda: run_path_sweep(cfg, tmp_path / "b", progress=False,
                                           figures=False)) == 0  # fmt: skip
    single, _ = run_path_following(parse_scenario(_file(moved)), quiet=True)
    results = np.load(tmp_path / "b" / "results.npz")
    first_results = np.load(tmp_path / "a" / "results.npz")
    for kind in ("los", "ilos"):
        f = "final_abs_cross_track"
        np.testing.assert_allclose(results[f"{kind}.{f}"], single[kind][f], rtol=1e-9)
        assert not np.allclose(results[f"{kind}.{f}"], first_results[f"{kind}.{f}"])


def test_ilos_removes_the_offset_on_every_sampled_vessel(tmp_path):
    spec = VariationSpec(0.2, sea=SeaVariation(current_speed=(0.1, 0.2),
                                               current_direction_deg=0.0))  # fmt: skip
    cfg = PathSweepConfig(file=_file(MISSION), n=6, variation=spec, seed=1)
    summary = run_path_sweep(cfg, tmp_path / "s", progress=False)
    r = np.load(tmp_path / "s" / "results.npz")
    speed = np.hypot(r["current"][:, 0], r["current"][:, 1])
    assert np.all((speed >= 0.1) & (speed <= 0.2)) and np.ptp(r["plant.m"]) > 0
    # on the last leg (north, the current across it) plain LOS settles at
    # Delta tan(crab angle) off the leg, ILOS near it
    assert np.all(r["ilos.final_abs_cross_track"] < 0.5 * r["los.final_abs_cross_track"])
    assert np.all(r["los.final_abs_cross_track"] > 0.2)
    assert summary["guidance"]["los"]["final_abs_cross_track"]["mean"] == pytest.approx(
        float(np.mean(r["los.final_abs_cross_track"])), rel=1e-12
    )
    assert (tmp_path / "s" / "cross_track.png").stat().st_size > 0
    # resuming adopts the chunks; another seed in the folder is refused
    again = run_path_sweep(cfg, tmp_path / "s", progress=False, figures=False)
    assert again == summary
    with pytest.raises(ValueError, match="seed"):
        run_path_sweep(PathSweepConfig(file=_file(MISSION), n=6, variation=spec, seed=2),
                       tmp_path / "s", progress=False)  # fmt: skip


def test_path_sweep_cli_and_its_refusals(tmp_path, capsys):
    path = tmp_path / "m.toml"
    path.write_text(MISSION + CURRENT)
    args = ["sweep", "--scenario", str(path), "--n", "2", "--variation", "0.1", "--no-figures"]
    assert main(args + ["--json", "--out", str(tmp_path / "o")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out["guidance"]) == {"los", "ilos"}
    for bad, word in ((["--sea-states", "0.1:1.5"], "--sea-states"),
                      (["--eta-std", "0.01"], "noise"),
                      (["--controllers", "C4"], "--controllers"),
                      (["--current", "0.1"], "both"),
                      (["--dt", "0.01"], "--dt")):  # fmt: skip
        assert main(args + bad + ["--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert word in err and err.count("\n") == 1, err
        assert not (tmp_path / "bad").exists()


def test_an_mmg_ship_varies_its_mass_and_hull_and_keeps_the_rest():
    # the variation model's draw for an MMG ship (no rollout): MMG_FIELDS each within the
    # spread, every other coefficient (the propeller's, the rudder's, the sizes) as given
    import jax.numpy as jnp

    from usvjax.experiments.path_sweep import check_path_variation
    from usvjax.experiments.variation import MMG_FIELDS, sample
    from usvjax.vessels.mmg import kvlcc2

    ship = kvlcc2()
    s = sample(VariationSpec(0.2), ship, jnp.zeros(3), jnp.zeros(3), 0, jnp.arange(8))
    for name in ship._fields:
        drawn, nominal = np.asarray(getattr(s.plant, name)), float(getattr(ship, name))
        if name in MMG_FIELDS and nominal != 0.0:
            assert np.ptp(drawn) > 0, name
            np.testing.assert_array_less(np.abs(drawn / nominal - 1), 0.2 + 1e-12)
        else:
            np.testing.assert_array_equal(drawn, nominal)
    sc = parse_scenario(_file(KVLCC2.read_text()))
    with pytest.raises(ValueError, match="does not vary"):
        check_path_variation(VariationSpec(0.1, per_coefficient={"Iz": 0.1}), sc)


@pytest.mark.slow
def test_without_variation_a_sampled_mmg_ship_is_the_single_run(tmp_path):
    # scenarios/kvlcc2_rudder.toml through the batched sweep: the same numbers as usvjax run
    file = _file(KVLCC2.read_text())
    cfg = PathSweepConfig(file=file, n=2, variation=VariationSpec(0.0))
    run_path_sweep(cfg, tmp_path / "s", progress=False, figures=False)
    single, _ = run_path_following(parse_scenario(file), quiet=True)
    results = np.load(tmp_path / "s" / "results.npz")
    for kind in ("los", "ilos"):
        for f in ("mean_abs_cross_track", "final_abs_cross_track", "max_abs_cross_track"):
            np.testing.assert_allclose(results[f"{kind}.{f}"], single[kind][f], rtol=1e-9)
