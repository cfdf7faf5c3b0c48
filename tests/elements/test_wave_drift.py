"""The mean wave drift element (usvjax.elements.wave_drift): its closed form, its place
in the plant's force, its push on the ship, and its scenario table."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.backend.context import PLAIN
from usvjax.config.scenario import parse_scenario
from usvjax.elements import ELEMENTS, PlantInputs
from usvjax.elements.disturbances import environmental_force
from usvjax.elements.wave_drift import WaveDrift, drift_force, wave_drift
from usvjax.elements.waves import WaveParams, wave_components, wave_force
from usvjax.guidance.trajectories import get_trajectory
from usvjax.vec3 import Vec3

RHO, G = 1025.0, 9.81


def _full():
    """Full reflection, R = 1 (the short-wave bound)."""
    return wave_drift(reflection=1.0)


def _one_component(a, beta):
    return WaveParams(jnp.array([2.0]), jnp.array([a]), jnp.ones(1), jnp.zeros(1),
                      jnp.zeros(1), jnp.array([math.cos(beta), math.sin(beta)]))  # fmt: skip


@pytest.mark.parametrize("beta, psi", [(0.0, 0.0), (0.0, math.pi / 2), (0.7, 0.2), (2.5, -1.0)])
def test_one_component_gives_the_closed_form(beta, psi):
    a, R, L, B = 0.03, 0.8, 1.255, 0.29
    drift = wave_drift(reflection=R, length=L, beam=B)
    f = drift_force(drift, jnp.array([a]), jnp.array([math.cos(beta), math.sin(beta)]),
                    math.cos(psi), math.sin(psi))  # fmt: skip
    width = B * abs(math.cos(beta - psi)) + L * abs(math.sin(beta - psi))
    expect = 0.5 * RHO * G * (R * a) ** 2 * width
    np.testing.assert_allclose([f.x, f.y, f.z],
                               [expect * math.cos(beta), expect * math.sin(beta), 0.0],
                               rtol=1e-12, atol=1e-15)  # fmt: skip


def test_head_seas_meet_the_beam_and_beam_seas_the_length():
    drift = wave_drift(reflection=1.0, length=2.0, beam=0.5)
    head = drift_force(drift, jnp.array([0.1]), jnp.array([1.0, 0.0]), 1.0, 0.0)
    beam = drift_force(drift, jnp.array([0.1]), jnp.array([1.0, 0.0]), 0.0, 1.0)
    assert float(beam.x) / float(head.x) == pytest.approx(2.0 / 0.5, rel=1e-12)


def test_an_irregular_sea_drifts_as_its_significant_height_says():
    hs, beta = 0.12, 0.4
    sea = wave_components(hs, 1.0, beta, 23.8, seed=3, n=400)
    f = drift_force(_full(), sea.amplitude, sea.direction, math.cos(beta), math.sin(beta))
    # head seas: D = B; sum a_i^2 / 2 ~ H_s^2 / 16 (the spectrum's normalisation, 0.5 %,
    # and the realisation's random frequencies, a few per cent at n = 400)
    expect = RHO * G * 0.29 * hs**2 / 16
    assert math.hypot(float(f.x), float(f.y)) == pytest.approx(expect, rel=0.05)
    assert math.atan2(float(f.y), float(f.x)) == pytest.approx(beta, abs=1e-12)


def test_the_element_reads_the_rollouts_sea_through_plant_inputs():
    sea = wave_components(0.1, 1.0, 1.0, 23.8, seed=0, n=20)
    dist = usvjax.disturbance(waves=sea, elements=(_full(),))
    ref = get_trajectory("SET1")(0.0)
    x = PlantInputs(0.0, Vec3(0.0, 0.0, 0.3), Vec3(0.0, 0.0, 0.0), ref, PLAIN, dist)
    psi = float(ref.eta_d.psi) + 0.3
    expect = drift_force(dist.registered[0], sea.amplitude, sea.direction, math.cos(psi),
                         math.sin(psi))  # fmt: skip
    got = dist.registered[0].earth_force(x)
    np.testing.assert_allclose([got.x, got.y], [expect.x, expect.y], rtol=1e-12)


@pytest.fixture(scope="module")
def pushed():
    """C1 on SET1 at sea, history kept, with R = 0 and R = 1: one structure, one program
    (R is a leaf), so the pair compiles once."""
    sea = wave_components(0.15, 1.0, math.pi / 2, 23.8, seed=2, n=30)

    def run(reflection):
        dist = usvjax.disturbance(dm=False, ds=False, waves=sea,
                                  elements=(wave_drift(reflection=reflection),))  # fmt: skip
        return usvjax.simulate("C1", "SET1", dist=dist, dt=0.01, t_final=20.0).history

    return sea, run(0.0), run(1.0)


def test_the_drift_joins_d_s_on_the_plant(pushed):
    sea, _, hist = pushed
    t, eta = np.asarray(hist.t), np.asarray(hist.eta)
    for k in (0, 700, 1999):
        first = wave_force(sea, t[k])
        drift = drift_force(_full(), sea.amplitude, sea.direction, math.cos(eta[k, 2]),
                            math.sin(eta[k, 2]))  # fmt: skip
        off = environmental_force(t[k], jnp.zeros(3), jnp.zeros((3, 2)))  # ds = false
        expect = [first.x + drift.x + off.x, first.y + drift.y + off.y, 0.0]
        np.testing.assert_allclose(hist.d_s[k], expect, rtol=1e-9, atol=1e-9)


def test_the_sea_pushes_the_ship_off_its_track_the_way_the_waves_travel(pushed):
    # waves towards +y (beta = 90 deg): the mean drift pushes the error along +y until
    # the law has worked it off; the first-order force averages out, so R = 0 does not
    _, calm, drifting = pushed
    shift = np.mean(drifting.e, axis=0) - np.mean(calm.e, axis=0)
    assert shift[1] > 1e-3
    assert abs(shift[0]) < 0.01 * shift[1]


def test_the_element_is_registered_by_its_entry_point():
    assert "wave_drift" in ELEMENTS
    assert ELEMENTS["wave_drift"].name == "wave_drift"


_SEA = {"hs": 0.1, "tp": 1.0}


def _scenario(drift, waves=_SEA, preset="cybership2"):
    env = {"waves": waves, "wave_drift": drift} if waves else {"wave_drift": drift}
    return {"vessel": {"preset": preset}, "environment": env,
            "simulation": {"t_final": 1.0, "dt": 0.01}}  # fmt: skip


def test_the_table_builds_the_element_with_the_presets_hull():
    sc = parse_scenario(_scenario({"reflection": 0.5}))
    (el,) = sc.dist.registered
    assert isinstance(el, WaveDrift)
    assert (float(el.reflection), float(el.length), float(el.beam)) == (0.5, 1.255, 0.29)
    otter = parse_scenario(_scenario({"draft": 0.2}, preset="otter")).dist.registered[0]
    assert (float(otter.length), float(otter.beam)) == (2.0, 1.08)


@pytest.mark.parametrize(
    "drift, waves, message",
    [
        ({"reflection": 2.0}, _SEA, r"\[environment.wave_drift\] reflection must be <= 1"),
        ({"reflection": True}, _SEA, r"\[environment.wave_drift\] reflection must be a number"),
        ({"reflection": 1.0, "beam": -1.0}, _SEA, r"\[environment.wave_drift\] beam must be > 0"),
        (
            {"reflection": 1.0, "rho": float("nan")},
            _SEA,
            r"\[environment.wave_drift\] rho must be finite",
        ),
        (
            {"reflection": 1.0, "width": 1.0},
            _SEA,
            r"unknown key\(s\) \['width'\] in \[environment.wave_drift\]",
        ),
        ({"reflection": 1.0}, None, r"\[environment.wave_drift\] needs \[environment.waves\]"),
        ({}, _SEA, r"\[environment.wave_drift\] needs reflection .* or draft"),
        ({"reflection": 0.5, "draft": 0.1}, _SEA, "one of them"),
        ({"draft": 0.0}, _SEA, r"\[environment.wave_drift\] draft must be > 0"),
    ],
)
def test_a_bad_table_is_refused_naming_the_key(drift, waves, message):
    with pytest.raises(ValueError, match=message):
        parse_scenario(_scenario(drift, waves))


def test_an_unknown_environment_table_names_the_registered_ones():
    with pytest.raises(ValueError, match=r"no table \[environment.swell\].*wave_drift"):
        parse_scenario({"environment": {"swell": {}}})


def test_the_python_api_refuses_a_drift_without_a_sea():
    with pytest.raises(ValueError, match="WaveDrift needs waves"):
        usvjax.disturbance(elements=(_full(),))


def test_the_drift_is_differentiable_in_its_settings():
    sea = wave_components(0.1, 1.0, 0.0, 23.8, seed=0, n=10)
    grad = jax.grad(lambda r: drift_force(_full()._replace(reflection=r), sea.amplitude,
                                          sea.direction, 1.0, 0.0).x)(1.0)  # fmt: skip
    assert float(grad) == pytest.approx(2 * 0.5 * RHO * G * 0.29 * float(jnp.sum(sea.amplitude**2)))


def test_ursells_reflection_against_scipys_bessel_functions():
    from scipy.special import i1, k1, k1e

    from usvjax.elements.wave_drift import bessel_k1e, ursell_reflection

    x = np.array([1e-3, 0.05, 0.3, 1.0, 1.99, 2.0, 2.01, 5.0, 30.0])
    np.testing.assert_allclose(bessel_k1e(x), k1e(x), rtol=2.2e-7)
    expect = np.pi * i1(x) / np.sqrt(np.pi**2 * i1(x) ** 2 + k1(x) ** 2)
    np.testing.assert_allclose(ursell_reflection(x), expect, rtol=1e-8)
    # the limits: no reflection of very long waves, full reflection of short ones
    assert float(ursell_reflection(1e-3)) == pytest.approx(np.pi / 2 * 1e-6, rel=1e-3)
    assert float(ursell_reflection(300.0)) == 1.0


def test_a_draft_gives_each_component_its_own_reflection():
    omega, a, T = jnp.array([2.0, 6.0]), jnp.array([0.05, 0.02]), 0.15
    drift = wave_drift(draft=T, length=2.0, beam=1.0)
    f = drift_force(drift, a, jnp.array([1.0, 0.0]), 1.0, 0.0, omega)  # head seas: D = B
    from scipy.special import i1, k1

    kt = np.asarray(omega) ** 2 / G * T
    R = np.pi * i1(kt) / np.sqrt(np.pi**2 * i1(kt) ** 2 + k1(kt) ** 2)
    expect = 0.5 * RHO * G * 1.0 * np.sum((R * np.asarray(a)) ** 2)
    assert float(f.x) == pytest.approx(expect, rel=1e-7)
    # the longer wave reflects far less: drift is a short-wave force
    assert R[0] < 0.1 * R[1]
