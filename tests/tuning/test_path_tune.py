"""Gradient tuning of a guidance law (tuning/path_tune.py): the loss's gradient through
the path-following rollout against central differences, a falling loss, the tuned values
written as a [guidance] table, and the command line's refusals."""

import json
import tomllib

import jax
import numpy as np
import pytest

from tests.missions import otter_mission
from tuning.path_tune import draw_vessels, path_loss, tune_guidance
from usvjax.cli import main
from usvjax.experiments.variation import VariationSpec

MISSION = otter_mission([[0.0, 0.0], [20.0, 0.0], [20.0, 25.0]], 40.0, current_deg=0.0)
FILE = tomllib.loads(MISSION)
TUNED = ("lookahead", "kappa", "wn")


@pytest.mark.slow  # reverse mode through path following: ~17 s cold
def test_gradient_matches_central_differences():
    batch = draw_vessels(FILE, VariationSpec(0.1), 0, 2)
    loss_fn, theta0 = path_loss(FILE, "ilos", batch, TUNED, effort_weight=0.5)
    vg = jax.jit(jax.value_and_grad(lambda th: loss_fn(th)[0]))
    theta = theta0 + 0.05
    value, grad = vg(theta)
    assert float(loss_fn(theta0)[0]) == pytest.approx(1.5, rel=1e-12)  # 1 + w at the start
    for i, name in enumerate(TUNED):
        h = 1e-4
        e = np.zeros(len(TUNED))
        e[i] = h
        fd = (float(vg(theta + e)[0]) - float(vg(theta - e)[0])) / (2 * h)
        assert abs(float(grad[i])) > 1e-3, name
        np.testing.assert_allclose(float(grad[i]), fd, rtol=1e-3, err_msg=name)


@pytest.mark.slow  # end-to-end guidance tuning: ~16 s cold
def test_tuning_lowers_the_loss_and_writes_a_guidance_table(tmp_path):
    kwargs = dict(kind="ilos", tuned=TUNED, variation=VariationSpec(0.1), iters=4, batch=2,
                  heldout=2, progress=False)  # fmt: skip
    summary = tune_guidance(FILE, tmp_path / "t", **kwargs)
    assert summary["train_loss_final"] < summary["train_loss_initial"]
    assert summary["rejected_steps"] == 0
    table = json.loads((tmp_path / "t" / "guidance.json").read_text())["guidance"]
    assert table["kind"] == "ilos" and set(table) == {"kind", *TUNED}
    assert table == {"kind": "ilos", **summary["tuned"]}
    # a rerun resumes to the same result; another configuration is refused
    assert tune_guidance(FILE, tmp_path / "t", **kwargs)["tuned"] == summary["tuned"]
    with pytest.raises(ValueError, match="guidance tuning"):
        tune_guidance(FILE, tmp_path / "t", **(kwargs | {"iters": 5}))


@pytest.mark.slow  # three path-following losses traced and lowered: ~1.5 s warm, ~4 s cold
def test_another_seed_a_moved_waypoint_and_an_untuned_number_lower_to_the_same_program():
    """The vessels, the path and the untuned guidance numbers are values of the loss's
    program: another seed's batch, a moved waypoint (as many legs) and another zeta lower
    to the same program, which JAX's persistent cache then serves to the next run (values
    baked in as constants would change it)."""
    moved = otter_mission([[0.0, 0.0], [25.0, 0.0], [25.0, 30.0]], 40.0, current_deg=0.0)
    moved = tomllib.loads(moved.replace("wn = 1.0", "wn = 1.0\nzeta = 0.8"))
    texts, scales = [], []
    for seed, file in ((0, FILE), (1, FILE), (0, moved)):
        batch = draw_vessels(file, VariationSpec(0.1), seed, 2)
        loss, theta0 = path_loss(file, "ilos", batch, TUNED, effort_weight=0.5)
        texts.append(jax.jit(loss.fn).lower(theta0, loss.data).as_text())
        scales.append(np.asarray(loss.data.scale))
    assert texts[0] == texts[1] == texts[2]
    assert not np.allclose(scales[0], scales[2])  # the moved path's own start


def test_bad_requests_fail_in_one_line(tmp_path, capsys):
    with pytest.raises(ValueError, match="los does not read kappa"):
        tune_guidance(FILE, tmp_path / "a", kind="los", tuned=("kappa",))
    with pytest.raises(ValueError, match="distinct names"):
        tune_guidance(FILE, tmp_path / "b", tuned=("speed",))
    path = tmp_path / "m.toml"
    path.write_text(MISSION)
    for bad, word in ((["--dt", "0.01"], "--dt"), (["--method", "cmaes"], "adam"),
                      (["--controller", "PID"], "guidance law 'pid'"),
                      (["--sea-states", "0.1:1.5"], "--sea-states")):  # fmt: skip
        code = main(["tune", "--scenario", str(path), "--out", str(tmp_path / "bad")] + bad)
        err = capsys.readouterr().err
        assert code == 2 and word in err and err.count("\n") == 1, err
        assert not (tmp_path / "bad").exists()
