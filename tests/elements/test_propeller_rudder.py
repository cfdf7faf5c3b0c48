"""One propeller and a rudder as MMG (usvjax.elements.propeller_rudder), and the MMG ship
as a vessel of the closed loop (usvjax.vessels.mmg_hull): the element gives back the
shaft speed and rudder angle that made a force, its force is the MMG model's (itself
checked against shipmmg), a moment beyond the rudder's reach saturates it, the signs
follow Yasukawa's convention, and the closed loop's plant equation is the replay's
mmg_acceleration. No rollout compiled: one vmapped program of the element."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from usvjax.config.scenario import parse_scenario
from usvjax.elements.propeller_rudder import PropellerRudder, propeller_rudder_of
from usvjax.vec3 import Vec3
from usvjax.vessels.hull import VesselParams, body_acceleration
from usvjax.vessels.mmg import kvlcc2, mmg_acceleration, mmg_forces
from usvjax.vessels.mmg_hull import hull_force, linear_model

SHIP = kvlcc2()
ELEMENT = propeller_rudder_of(SHIP, 20.0)


@jax.jit
def _solve(el, tau, V):
    # (n, delta, delivered, shortfall) per case, one program for every test here
    def one(t, v):
        t, v = Vec3(*t), Vec3(*v)
        n, delta = el.inputs(t, v)
        return n, delta, jnp.stack(list(el.deliver(t, v))), jnp.stack(list(el.shortfall(t, v)))

    return jax.vmap(one)(tau, V)


def _cases(count, seed, n_range=(5.0, 18.0), delta_deg=30.0):
    rng = np.random.default_rng(seed)
    V = np.stack([rng.uniform(0.6, 1.4, count), rng.uniform(-0.05, 0.05, count),
                  rng.uniform(-0.03, 0.03, count)], axis=1)  # fmt: skip
    n = rng.uniform(*n_range, count)
    delta = np.radians(rng.uniform(-delta_deg, delta_deg, count))
    return V, n, delta


def _forces(V, n, delta):
    f = [mmg_forces(SHIP, tuple(v), ni, di) for v, ni, di in zip(V, n, delta, strict=True)]
    return np.array([[float(x.X_P + x.X_R), float(x.Y_R + x.Y_P), float(x.N_R + x.N_P)]
                     for x in f])  # fmt: skip


def test_a_force_the_propeller_and_rudder_made_gives_back_their_inputs():
    V, n, delta = _cases(40, 0)
    made = _forces(V, n, delta)
    tau = made * np.array([1.0, 0.0, 1.0])  # surge and yaw commanded, no sway
    got_n, got_delta, given, short = _solve(ELEMENT, jnp.asarray(tau), jnp.asarray(V))
    np.testing.assert_allclose(got_n, n, rtol=1e-6)
    np.testing.assert_allclose(got_delta, delta, rtol=1e-6, atol=1e-9)
    # the sway force is the rudder's own, Y_R, which was not commanded
    np.testing.assert_allclose(given, made, rtol=1e-6, atol=1e-6)
    assert not np.any(np.asarray(short))


def test_what_it_gives_is_the_mmg_models_propeller_and_rudder_force():
    V, n, delta = _cases(10, 1)
    tau = _forces(V, n, delta) * np.array([0.9, 0.0, 1.1])
    got_n, got_delta, given, _ = _solve(ELEMENT, jnp.asarray(tau), jnp.asarray(V))
    np.testing.assert_allclose(given, _forces(V, np.asarray(got_n), np.asarray(got_delta)),
                               rtol=1e-12, atol=1e-10)  # fmt: skip


def test_a_positive_yaw_moment_is_a_positive_rudder_angle():
    # Yasukawa's convention: delta > 0 turns the ship to positive r (starboard)
    V = np.array([[1.1, 0.0, 0.0], [1.1, 0.0, 0.0]])
    tau = np.array([[60.0, 0.0, 80.0], [60.0, 0.0, -80.0]])
    _, delta, given, _ = _solve(ELEMENT, jnp.asarray(tau), jnp.asarray(V))
    assert float(delta[0]) > 0 > float(delta[1])
    assert float(given[0, 2]) == pytest.approx(80.0, rel=1e-6)
    assert float(given[0, 1]) < 0  # the rudder's side force pushes the stern to port


def test_beyond_the_rudders_reach_the_angle_saturates_and_the_moment_falls_short():
    V = np.array([[1.0, 0.0, 0.0]] * 2)
    tau = np.array([[50.0, 0.0, 1e4], [1e5, 0.0, 0.0]])
    n, delta, given, short = _solve(ELEMENT, jnp.asarray(tau), jnp.asarray(V))
    assert float(delta[0]) == pytest.approx(math.radians(35.0))
    assert float(given[0, 2]) < 1e4 and np.asarray(short)[0].tolist() == [0.0, 0.0, 1.0]
    assert float(n[1]) == pytest.approx(20.0)  # the shaft at its limit
    assert np.asarray(short)[1].tolist() == [1.0, 0.0, 0.0]


def test_the_mmg_ship_in_the_loop_moves_as_the_replay_integrates_it():
    # the closed loop's plant, M^-1 (tau - C(V) V - D(V) V), against mmg_acceleration
    # astern too, with the screw's side force of a fitted ship
    ship = kvlcc2(Y_P_astern=-0.03, N_P_astern=0.005)
    V, n, delta = _cases(12, 2, n_range=(-5.0, 18.0))
    V[:3, :] = [[0.0, 0.0, 0.0], [0.4, 0.0, 0.0], [-0.2, 0.05, 0.01]]
    assert np.any(n < 0)
    for v, ni, di in zip(V, n, delta, strict=True):
        f = mmg_forces(ship, tuple(v), ni, di)
        tau = Vec3(f.X_P + f.X_R, f.Y_R + f.Y_P, f.N_R + f.N_P)
        loop = body_acceleration(ship, 0.3, Vec3(*v), tau, Vec3(0.0, 0.0, 0.0))
        replay = mmg_acceleration(ship, tuple(v), ni, di)
        np.testing.assert_allclose(np.asarray(loop), np.asarray(replay), rtol=1e-12,
                                   atol=1e-15)  # fmt: skip


def test_the_linear_model_is_the_hulls_slope_at_the_speed():
    U = 1.179
    model = linear_model(SHIP, U)
    assert isinstance(model, VesselParams)
    slope = jax.jacfwd(lambda w: jnp.stack(list(hull_force(SHIP, w))))(jnp.array([U, 0.0, 0.0]))
    np.testing.assert_allclose([model.Y_v, model.Y_r, model.N_v, model.N_r],
                               [slope[1, 1], slope[1, 2], slope[2, 1], slope[2, 2]],
                               rtol=1e-9)  # fmt: skip
    # X_u: the resistance at U divided by U (a secant, not the slope 2 X_H / U)
    assert float(model.X_u) * U == pytest.approx(float(hull_force(SHIP, (U, 0.0, 0.0)).x))
    assert float(model.m - model.X_udot) == pytest.approx(float(SHIP.m + SHIP.m_x))
    assert float(model.Iz - model.N_rdot) == pytest.approx(
        float(SHIP.I_zG + SHIP.x_G**2 * SHIP.m + SHIP.J_z))  # fmt: skip


_PATH = {
    "vessel": {"family": "mmg"},
    "trajectory": {
        "kind": "waypoints",
        "points": [[0.0, 0.0], [100.0, 0.0]],
        "speed": 1.0,
        "turn_radius": 25.0,
    },
    "guidance": {"kind": "los", "lookahead": 21.0},
    "actuators": {"propeller_rudder": {"n_max": 20.0}},
    "disturbance": {"dm": False, "ds": False},
}


def test_the_scenario_table_builds_it_from_the_ships_own_coefficients():
    s = parse_scenario(_PATH)
    (el,) = [e for e in s.dist.elements if isinstance(e, PropellerRudder)]
    assert float(el.ship.A_R) == float(SHIP.A_R) and float(el.n_min) == -20.0
    assert isinstance(s.model, VesselParams)  # the ship's linear model at 1 m/s
    assert float(s.model.N_r) == pytest.approx(float(linear_model(SHIP, 1.0).N_r))
    # on a 3-DOF vessel: KVLCC2's propeller and rudder, any of its keys set
    other = dict(_PATH, vessel={"preset": "cybership2"},
                 actuators={"propeller_rudder": {"n_max": 20.0, "A_R": 0.02}})  # fmt: skip
    (el,) = [e for e in parse_scenario(other).dist.elements if isinstance(e, PropellerRudder)]
    assert float(el.ship.A_R) == 0.02 and float(el.ship.D_p) == float(SHIP.D_p)


@pytest.mark.parametrize(
    ("change", "message"),
    [
        ({"actuators": {"propeller_rudder": {}}}, "needs n_max"),
        ({"actuators": {"propeller_rudder": {"n_max": 20.0, "A_R": 0.1}}}, "ship's own"),
        ({"actuators": {"propeller_rudder": {"n_max": 20.0, "n_min": 1.0}}}, "n_min"),
        ({"actuators": {"propeller_rudder": {"n_max": 20.0, "delta_max_deg": 90}}},
         "delta_max_deg"),
        ({"actuators": {"propeller_rudder": {"n_max": 20.0, "k_2": "x"}}}, "k_2"),
    ],
)  # fmt: skip
def test_a_bad_table_is_refused_naming_the_key(change, message):
    with pytest.raises(ValueError, match=message):
        parse_scenario({**_PATH, **change})


def test_trajectory_tracking_is_refused_on_a_propeller_and_rudder():
    tracking = {"vessel": {"family": "mmg"}, "model": {"preset": "cybership2"},
                "actuators": {"propeller_rudder": {"n_max": 20.0}}}  # fmt: skip
    with pytest.raises(ValueError, match="needs a sway force"):
        parse_scenario(tracking)
    with pytest.raises(ValueError, match="needs a 3-DOF \\[model\\]"):
        parse_scenario({"vessel": {"family": "mmg"}})


def test_an_mmg_ship_as_the_controllers_model_is_refused(tmp_path):
    (tmp_path / "ship.toml").write_text('[vessel]\nfamily = "mmg"\n')
    model = {"file": str(tmp_path / "ship.toml")}
    with pytest.raises(ValueError, match="must be a 3-DOF model"):
        parse_scenario({**_PATH, "model": model})


@pytest.mark.slow
def test_the_kvlcc2_follows_its_path_on_its_propeller_and_rudder():
    # scenarios/kvlcc2_rudder.toml, LOS and ILOS: on the first leg the ship holds the
    # guidance speed and the force reaching the hull is its resistance there,
    # (1/2) rho L d U^2 R'_0 (the rudder amidships); after the turns it is back on the path
    from pathlib import Path

    from usvjax.config.scenario import load_scenario
    from usvjax.experiments.path_run import run_path_following

    root = Path(__file__).resolve().parents[2]
    entries, histories = run_path_following(load_scenario(root / "scenarios/kvlcc2_rudder.toml"),
                                            quiet=True)  # fmt: skip
    U = 1.179
    resistance = 0.5 * float(SHIP.rho * SHIP.L * SHIP.d * SHIP.R_0) * U**2
    for kind, (t, eta, _, tau) in histories.items():
        t, eta, tau = np.asarray(t), np.asarray(eta), np.asarray(tau)
        leg = (t > 50.0) & (t < 95.0)
        speed = np.hypot(*np.gradient(eta[:, :2], t, axis=0).T)[leg]
        np.testing.assert_allclose(speed, U, rtol=1e-6)
        np.testing.assert_allclose(tau[leg], [[resistance, 0.0, 0.0]] * int(leg.sum()),
                                   rtol=1e-6, atol=1e-6)  # fmt: skip
        e = entries[kind]
        assert not e["diverged"], kind
        assert e["final_abs_cross_track"] < 1.0, (kind, e)  # 0.33 m LOS, 0.81 m ILOS
        assert e["max_abs_cross_track"] < 2.5 * 7.0, (kind, e)  # 17.4 m in the first turn


def test_its_derivative_is_finite_and_the_allocations():
    # within reach the force given follows the command one for one in surge and yaw, and
    # the rudder's side force follows the moment by (1 + a_H) / (x_R + a_H x_H) (both are
    # F_N cos(delta) times their lever, Y_R's -(1 + a_H), N_R's -(x_R + a_H x_H)): a
    # gradient through the four Newton rounds (what tuning differentiates), no NaN
    def given(x):
        return jnp.stack(list(ELEMENT.deliver(Vec3(x[0], 0.0, x[1]), Vec3(x[2], x[3], x[4]))))

    for x in ([50.0, 0.0, 1.179, 0.0, 0.0], [60.0, 40.0, 1.1, 0.01, -0.005]):
        jac = np.asarray(jax.jacrev(given)(jnp.asarray(x)))
        assert np.all(np.isfinite(jac))
        side = (1 + float(SHIP.a_H)) / float(SHIP.x_R + SHIP.a_H * SHIP.x_H)
        np.testing.assert_allclose(jac[:, :2], [[1.0, 0.0], [0.0, side], [0.0, 1.0]],
                                   atol=1e-9)  # fmt: skip


def test_a_tracking_sweep_of_an_mmg_ship_is_refused_in_one_line():
    from usvjax.config.scenario import setting_of

    tracking = parse_scenario({"vessel": {"family": "mmg"}, "model": {"preset": "cybership2"}})
    with pytest.raises(ValueError, match="under the path autopilot"):
        setting_of("SET1", "cybership2", tracking)
