"""Propellers with K_T(J) (usvjax.elements.kt_propellers): the thrust is the MMG model's
propeller force (checked against usvjax.vessels.mmg, itself checked against shipmmg), at
the bollard the element is the static allocation of usvjax.elements.allocation, under
way its ahead limit falls as K_T(J) says, the shaft speed inverts the thrust, and the
scenario table builds it. Eager arithmetic only: nothing here compiles a rollout."""

import math

import jax.numpy as jnp
import numpy as np
import pytest

from usvjax.config.scenario import parse_scenario
from usvjax.elements.allocation import thrusters
from usvjax.elements.kt_propellers import (
    KTPropellers,
    kt_propellers,
    shaft_speed,
    thrust,
    thrust_limits,
)
from usvjax.vec3 import Vec3
from usvjax.vessels.mmg import kvlcc2, mmg_forces

KT = [0.2931, -0.2753, -0.1385]  # KVLCC2's K_T(J), as usvjax.vessels.mmg.kvlcc2 has it
D, N_MAX = 0.195, 16.6  # an Otter-sized pair: about 120 N each at the bollard


def _otter(kt=KT, **kw):
    return kt_propellers([-1.0, -1.0], [-0.395, 0.395], D, kt, N_MAX, **kw)


def test_the_thrust_is_the_mmg_models_propeller_force():
    ship = kvlcc2()
    p = kt_propellers([0.0, 0.0], [-1.0, 1.0], float(ship.D_p),
                      [float(ship.k_0), float(ship.k_1), float(ship.k_2)], 20.0,
                      k_astern=float(ship.k_astern), thrust_deduction=float(ship.t_P),
                      rho=float(ship.rho))  # fmt: skip
    rng = np.random.default_rng(0)
    w_P = 0.4
    for _ in range(20):
        u, n = rng.uniform(0.0, 1.5), rng.uniform(-15.0, 15.0)
        expect = mmg_forces(ship, (u, 0.0, 0.0), n, 0.0, w_P=jnp.asarray(w_P)).X_P
        got = thrust(p, jnp.asarray(n), jnp.asarray(u * (1 - w_P)))
        np.testing.assert_allclose(got, expect, rtol=1e-12)


def test_at_the_bollard_it_is_the_static_allocation():
    # K_T without J terms: the thrust limits do not depend on the inflow, and the element
    # is the fixed thrusters of allocation.py with limits rho D^4 k n^2
    p = _otter(kt=[0.3, 0.0, 0.0], k_astern=0.17, n_min=-12.0)
    ahead, astern = 1025.0 * D**4 * 0.3 * N_MAX**2, -1025.0 * D**4 * 0.17 * 12.0**2
    static = thrusters([(-1.0, -0.395, 0.0, ahead, astern), (-1.0, 0.395, 0.0, ahead, astern)])
    rng = np.random.default_rng(1)
    for _ in range(20):
        tau = Vec3(*(jnp.asarray(v) for v in rng.uniform(-300.0, 300.0, 3)))
        V = Vec3(*(jnp.asarray(v) for v in rng.uniform(-1.0, 2.0, 3)))
        got, expect = p.deliver(tau, V), static.deliver(tau)
        np.testing.assert_allclose(np.asarray(got), np.asarray(expect), rtol=1e-12, atol=1e-12)
        np.testing.assert_array_equal(np.asarray(p.shortfall(tau, V)),
                                      np.asarray(static.shortfall(tau)))  # fmt: skip


def test_under_way_the_ahead_limit_falls_as_kt_of_j():
    p = _otter(wake=0.1)
    full = Vec3(jnp.asarray(1e4), jnp.asarray(0.0), jnp.asarray(0.0))
    at_rest = p.deliver(full, Vec3(0.0, 0.0, 0.0)).x
    under_way = p.deliver(full, Vec3(jnp.asarray(1.5), 0.0, 0.0)).x
    J = 1.5 * 0.9 / (N_MAX * D)
    kt_j = KT[0] + KT[1] * J + KT[2] * J**2
    np.testing.assert_allclose(at_rest, 2 * 1025.0 * N_MAX**2 * D**4 * KT[0], rtol=1e-12)
    np.testing.assert_allclose(under_way / at_rest, kt_j / KT[0], rtol=1e-12)
    assert 0.4 < under_way / at_rest < 0.6  # the Otter-sized pair keeps about half at 1.5 m/s
    # turning at speed: the inner propeller's inflow is the slower, r y_i for each
    V = Vec3(jnp.asarray(1.0), jnp.asarray(0.0), jnp.asarray(0.5))
    np.testing.assert_allclose([p.inflow(V, 0), p.inflow(V, 1)],
                               [(1.0 + 0.5 * 0.395) * 0.9, (1.0 - 0.5 * 0.395) * 0.9])  # fmt: skip


def test_a_command_within_reach_passes_on_in_surge_and_yaw_and_no_sway():
    p = _otter(wake=0.1, thrust_deduction=0.05)
    V = Vec3(jnp.asarray(1.0), jnp.asarray(0.05), jnp.asarray(0.1))
    tau = Vec3(jnp.asarray(60.0), jnp.asarray(25.0), jnp.asarray(-8.0))
    got = p.deliver(tau, V)
    np.testing.assert_allclose([got.x, got.y, got.z], [60.0, 0.0, -8.0], atol=1e-9)
    np.testing.assert_array_equal(np.asarray(p.shortfall(tau, V))[[0, 2]], [0.0, 0.0])
    assert not p.sway
    big = p.shortfall(Vec3(jnp.asarray(1e4), jnp.asarray(0.0), jnp.asarray(0.0)), V)
    assert float(big.x) == 1.0


@pytest.mark.parametrize("u_P", [0.0, 0.5, 1.4, -0.3])
def test_the_shaft_speed_gives_the_thrust_back(u_P):
    p = _otter(thrust_deduction=0.1)
    lo, hi = thrust_limits(p, jnp.asarray(u_P))
    for T in np.linspace(float(lo), float(hi), 9):
        n = shaft_speed(p, jnp.asarray(T), jnp.asarray(u_P))
        assert float(p.n_min) - 1e-9 <= float(n) <= float(p.n_max) + 1e-9
        np.testing.assert_allclose(thrust(p, n, jnp.asarray(u_P)), T, rtol=1e-9, atol=1e-9)


def _mission(**extra):
    table = {"x": [-1.0, -1.0], "y": [-0.395, 0.395], "diameter": D, "kt": KT, "n_max": N_MAX}
    table.update(extra)
    return {
        "vessel": {"preset": "otter"},
        "trajectory": {
            "kind": "waypoints",
            "points": [[0.0, 0.0], [30.0, 0.0], [30.0, 20.0]],
            "speed": 1.0,
            "turn_radius": 5.0,
        },  # fmt: skip
        "guidance": {"kind": "ilos"},
        "disturbance": {"dm": False, "ds": False},
        "actuators": {"kt_propellers": table},
    }


def test_the_table_builds_the_element_and_tracking_refuses_it():
    (el,) = parse_scenario(_mission(wake=0.1)).dist.registered
    assert isinstance(el, KTPropellers) and math.isclose(float(el.wake), 0.1)
    tracking = _mission()
    del tracking["guidance"]
    tracking["disturbance"] = {}
    with pytest.raises(ValueError, match="needs a sway force"):
        parse_scenario(tracking)
    with pytest.raises(ValueError, match=r"unknown key\(s\) \['pitch'\] in \[actuators.kt_pro"):
        parse_scenario(_mission(pitch=1.0))
    with pytest.raises(ValueError, match=r"\[actuators.kt_propellers\] needs n_max"):
        bad = _mission()
        del bad["actuators"]["kt_propellers"]["n_max"]
        parse_scenario(bad)
    with pytest.raises(ValueError, match="kt's k_0 must be > 0"):
        parse_scenario(_mission(kt=[0.0, -0.2, -0.1]))


@pytest.mark.slow
def test_in_the_shipped_scenario_the_thrust_falls_with_the_speed():
    # the same run with K_T's J terms off (the bollard's limits at every speed) is the
    # same compiled program: K_T's coefficients are values
    import dataclasses
    from pathlib import Path

    from usvjax.config.scenario import load_scenario
    from usvjax.experiments.path_run import run_path_following

    sc = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" /
                       "otter_kt_propellers.toml")  # fmt: skip
    (el,) = sc.dist.registered
    bollard = el._replace(kt=el.kt.at[1:].set(0.0))
    elements = tuple(bollard if e is el else e for e in sc.dist.elements)
    runs = [run_path_following(s, quiet=True) for s in
            (sc, dataclasses.replace(sc, dist=sc.dist._replace(elements=elements)))]  # fmt: skip
    for kind in sc.source["guidance"]["kind"]:
        (kt_entry, kt_hist), (b_entry, b_hist) = ((e[kind], h[kind]) for e, h in runs)
        assert not kt_entry["diverged"] and not b_entry["diverged"], kind
        cruise = [
            np.median(np.asarray(h[3])[np.asarray(h[0]) > 20.0, 0]) for h in (kt_hist, b_hist)
        ]
        # under way each propeller gives about half its bollard thrust: the hull gets
        # less surge force while the autopilot asks for more
        assert cruise[0] < 0.9 * cruise[1], (kind, cruise)
        assert kt_entry["mean_abs_tau"][0] > b_entry["mean_abs_tau"][0], kind
