"""Path following: LOS settles at the textbook offset in a cross current, ILOS removes it,
the current enters through the relative velocity (a ship at rest in the water drifts
with it), runs batch and differentiate, and `[guidance]` scenario files run or fail in
one line."""

import json
import math
import re

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.cli import main
from usvjax.elements.current import current_velocity
from usvjax.guidance.path_following import GuidanceSpec, follow_path, path_of
from usvjax.vessels.hull import Heading, body_acceleration

OTTER = usvjax.make_vessel("otter")
STRAIGHT = path_of([[0.0, 0.0], [300.0, 0.0]])
U, V_C, DELTA = 1.0, 0.2, 5.0


def _run(kind, current=(V_C, math.pi / 2), n_steps=6000, **kw):
    spec = GuidanceSpec(kind=kind, lookahead=DELTA, kappa=0.5, speed=U, wn=1.0).validate()
    return follow_path(OTTER, STRAIGHT, spec, dt=0.02, n_steps=n_steps, current=current, **kw)


def test_los_settles_at_the_crab_offset_and_ilos_removes_it():
    # the current flows towards +y (starboard of a path along x): the ship crabs into it
    # at psi = -asin(V_c / U) and LOS holds the course there, y_e = Delta tan(asin(V_c / U))
    los = _run("los")
    expected = DELTA * math.tan(math.asin(V_C / U))
    assert float(los.final_abs_cross_track) == pytest.approx(expected, rel=1e-3)
    _, (_, eta, cross, _) = _run("los", history=True)
    assert float(cross[-1]) > 0  # pushed to starboard, not to port
    assert float(eta[-1, 2]) == pytest.approx(-math.asin(V_C / U), abs=1e-3)
    ilos = _run("ilos")
    assert float(ilos.final_abs_cross_track) < 1e-3
    assert not bool(los.diverged) and not bool(ilos.diverged)


def test_no_current_no_offset():
    for kind in ("los", "ilos"):
        m = _run(kind, current=(0.0, 0.0), n_steps=2000)
        assert float(m.max_abs_cross_track) < 1e-9, kind


def test_a_ship_at_rest_in_the_water_drifts_with_the_current():
    v_c = current_velocity(0.3, math.radians(30.0))
    heading = Heading.of(0.7)
    V_r = usvjax.Vec3(0.0, 0.0, 0.0)
    V_r_dot = body_acceleration(OTTER, heading, V_r, usvjax.Vec3(0.0, 0.0, 0.0), V_r)
    assert all(float(a) == 0.0 for a in V_r_dot)  # no force: stays at rest in the water
    eta_dot = heading.to_earth(V_r) + v_c  # (5) in the relative velocity
    np.testing.assert_allclose(
        [float(a) for a in eta_dot],
        [0.3 * math.cos(math.radians(30)), 0.3 * math.sin(math.radians(30)), 0.0],
    )


def test_batched_currents_equal_single_runs_and_gradient_matches_differences():
    speeds = jnp.array([0.1, 0.2])
    batched = jax.vmap(lambda v: _run("los", current=(v, math.pi / 2), n_steps=1500))(speeds)
    for i, v in enumerate(speeds):
        single = _run("los", current=(v, math.pi / 2), n_steps=1500)
        np.testing.assert_allclose(
            batched.mean_abs_cross_track[i], single.mean_abs_cross_track, rtol=1e-12
        )

    def f(v):
        return _run("los", current=(v, math.pi / 2), n_steps=1500).mean_abs_cross_track

    g = float(jax.grad(f)(0.2))
    h = 1e-5
    fd = (float(f(0.2 + h)) - float(f(0.2 - h))) / (2 * h)
    assert g > 0  # a stronger cross current, a larger offset
    np.testing.assert_allclose(g, fd, rtol=1e-5)


PATH_FILE = """
[simulation]
dt = 0.02
t_final = 20.0

[vessel]
preset = "otter"

[trajectory]
kind = "waypoints"
points = [[0.0, 0.0], [10.0, 0.0], [10.0, 10.0]]
speed = 1.0
turn_radius = 2.0

[disturbance]
dm = false
ds = false
"""


def test_path_following_scenario_runs_and_prints_json(tmp_path, capsys):
    text = PATH_FILE + '[guidance]\nkind = ["los", "ilos"]\nlookahead = 5.0\nkappa = 0.5\n'
    text += "[environment.current]\nspeed = 0.2\ndirection_deg = 90.0\n"
    path = tmp_path / "p.toml"
    path.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out), "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert set(printed) == {"los", "ilos"}
    assert set(printed["los"]) == {
        "mean_abs_cross_track", "max_abs_cross_track", "final_abs_cross_track",
        "mean_abs_tau", "diverged", "t_diverged",
    }  # fmt: skip
    assert printed["los"]["mean_abs_tau"][1] == 0.0  # no sway force
    assert {p.name for p in out.glob("*.png")} == {"path.png", "cross_track.png"}


@pytest.mark.parametrize(
    "extra,match",
    [
        ("[guidance]\nkind = 'pid'\n", "kind must be one of"),
        ("[guidance]\nlookahed = 5.0\n", r"unknown key\(s\) \['lookahed'\]"),
        ("[guidance]\nlookahead = -5.0\n", "lookahead must be > 0"),
        ("[guidance]\nkind = 'ilos'\nkappa = 0.0\n", "kappa must be > 0"),
        ("[guidance]\n[controllers]\nlist = ['C2']\n", r"\[controllers\] does not apply"),
        ("[guidance]\n[environment.wave_drift]\n", r"needs \[environment.waves\]"),
        ("[guidance]\n[sensors]\ndelay = 0.1\n", "delay needs mode = 'sampled'"),
        ("[guidance]\n[environment.current]\nspeed = -0.2\n", "speed must be >= 0"),
        ("[guidance]\n[environment.current]\nspeed = nan\n", "must be finite"),
    ],
)
def test_bad_guidance_tables_fail_in_one_line_and_write_nothing(tmp_path, capsys, extra, match):
    path = tmp_path / "p.toml"
    path.write_text(PATH_FILE + extra)
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and re.search(match, err), err
    assert not out.exists()


def test_guidance_needs_a_waypoint_path_and_no_d_m(tmp_path, capsys):
    for text, match in [
        ("[trajectory]\nkind = 'SET1'\n[disturbance]\ndm = false\n[guidance]\n", "waypoints"),
        (PATH_FILE.replace("dm = false", "dm = true") + "[guidance]\n", "dm = false"),
    ]:
        path = tmp_path / "p.toml"
        path.write_text(text)
        assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
        assert match in capsys.readouterr().err


@pytest.mark.usefixtures("no_stored_results")
def test_a_history_run_of_another_horizon_compiles_nothing_and_is_the_metrics_run():
    from tests.compiles import compiles

    _run("los", n_steps=600, history=True)  # one program for every horizon
    # inside one block and past it (4,096 periods): the metrics-only references are the
    # programs of the tests above
    for n_steps in (2000, 6000):

        def run(n=n_steps):
            return _run("los", n_steps=n, history=True)

        assert compiles(run) == 0, n_steps
        metrics, (t, eta, cross, tau) = run()
        assert t.shape == cross.shape == (n_steps + 1,)
        assert eta.shape == tau.shape == (n_steps + 1, 3)
        np.testing.assert_allclose(t, np.arange(n_steps + 1) * 0.02, rtol=1e-12)
        scanned = _run("los", n_steps=n_steps)  # metrics only: one scan over the horizon
        for a, b in zip(metrics, scanned, strict=True):
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-15)
