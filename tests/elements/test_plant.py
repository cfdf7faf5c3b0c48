"""The rollout's one tuple of elements (usvjax.elements.plant): built-in and registered
elements side by side in the layout each role applies them in, the built-in ones read
and replaced by name as a view of that tuple, and a built-in element refused where a
registered one goes. Nothing here compiles a rollout."""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from usvjax import disturbance
from usvjax.elements.actuators import ForceLimit, ThrusterLag
from usvjax.elements.allocation import thrusters
from usvjax.elements.current import Current, gauss_markov_current
from usvjax.elements.of_disturbance import (
    channel_of,
    command_elements,
    measurement_elements,
    plant_force_elements,
    state_elements,
    velocity_elements,
)
from usvjax.elements.plant import DisturbanceParams
from usvjax.elements.sensors import sensor_noise
from usvjax.elements.waves import wave_components
from usvjax.elements.wind import wind_components
from usvjax.vec3 import Vec3, as_vec3


class Push(NamedTuple):
    force: jnp.ndarray

    def earth_force(self, x):
        return Vec3(self.force, 0.0 * self.force, 0.0 * self.force)


class Halve(NamedTuple):
    factor: jnp.ndarray

    def deliver(self, tau):
        return as_vec3(tau) * self.factor

    def shortfall(self, tau):
        return as_vec3(tau) * 0.0


class Offset(NamedTuple):
    value: jnp.ndarray

    def sample(self, k):
        zero = 0.0 * self.value
        return Vec3(self.value, zero, zero), Vec3(zero, zero, zero)


@pytest.fixture(scope="module")
def everything():
    sea = wave_components(0.5, 5.0, 0.0, 23.8, seed=1, n=4)
    wind = wind_components(4.0, 1.0, 1.255, seed=2, n=4)
    layout = ((-0.5, 0.1, 0.0, 2.0), (-0.5, -0.1, 0.0, 2.0), (0.4, 0.0, 1.5708, 1.0))
    return disturbance(
        waves=sea, wind=wind, current=(0.1, 0.3),
        current_variation=gauss_markov_current(0.02, 30.0, 0.3, seed=3, n=4),
        thrusters=thrusters(layout), max_tau=2.0, tau_smoothing=0.05, time_constant=0.3,
        rate_limit=4.0, noise=sensor_noise(0.01, 0.0, seed=4),
        elements=(Halve(jnp.asarray(0.5)), Push(jnp.asarray(1.0)), Offset(jnp.asarray(0.1))),
    )  # fmt: skip


def _names(elements):
    return [type(el).__name__ for el in elements]


def test_one_tuple_holds_every_element_in_the_layout(everything):
    assert _names(everything.elements) == [
        "ModellingUncertainty", "EnvironmentalForce", "WaveParams", "WindParams", "Current",
        "ThrusterLag", "SensorNoise", "Halve", "Push", "Offset", "Thrusters", "ForceLimit",
    ]  # fmt: skip
    assert _names(everything.registered) == ["Halve", "Push", "Offset"]


def test_each_role_meets_its_elements_in_the_order_it_applies_them(everything):
    forces = plant_force_elements(everything)
    assert _names(forces) == [
        "ModellingUncertainty",
        "EnvironmentalForce",
        "WaveParams",
        "WindParams",
        "Push",
    ]
    assert [channel_of(el) for el in forces] == ["d_m", "d_s", "d_s", "d_s", "d_s"]
    assert _names(velocity_elements(everything)) == ["Current"]
    assert _names(command_elements(everything)) == ["Halve", "Thrusters", "ForceLimit"]
    assert _names(state_elements(everything)) == ["ThrusterLag"]
    assert _names(measurement_elements(everything)) == ["SensorNoise", "Offset"]


def test_the_built_in_settings_are_views_of_the_tuple(everything):
    lag, limit = everything.element("lag"), everything.element("limit")
    assert everything.tau_time_constant is lag.time_constant
    assert everything.tau_rate_limit is lag.rate_limit
    assert everything.max_tau is limit.max_tau
    np.testing.assert_allclose(everything.tau_smoothing, 0.1)  # 0.05 of max_tau = 2
    assert everything.current is everything.element("current").velocity
    assert everything.current_variation is everything.element("current").variation
    bare = disturbance()
    for name in ("waves", "wind", "noise", "thrusters", "current", "current_variation",
                 "max_tau", "tau_smoothing", "tau_time_constant", "tau_rate_limit"):  # fmt: skip
        assert getattr(bare, name) is None, name
    with pytest.raises(AttributeError, match="no attribute 'wavez'"):
        _ = bare.wavez


def test_replacing_by_name_edits_the_one_element_and_keeps_the_layout(everything):
    other = wave_components(1.0, 6.0, 0.5, 23.8, seed=5, n=4)
    edited = everything._replace(waves=other, max_tau=jnp.full(3, 3.0))
    assert edited.waves is other
    np.testing.assert_array_equal(edited.max_tau, 3.0)
    assert edited.tau_smoothing is everything.tau_smoothing  # the limit's other setting stays
    assert _names(edited.elements) == _names(everything.elements)
    assert edited.wind is everything.wind and edited.registered == everything.registered

    fewer = everything._replace(dm_scale=None, waves=None, max_tau=None, tau_time_constant=None)
    assert _names(fewer.elements) == [
        "EnvironmentalForce", "WindParams", "Current", "SensorNoise", "Halve", "Push",
        "Offset", "Thrusters",
    ]  # fmt: skip
    assert fewer.dm_scale is None and fewer.ds_scale is everything.ds_scale

    added = disturbance()._replace(current=jnp.asarray([0.1, 0.0, 0.0]),
                                   current_variation=everything.current_variation)  # fmt: skip
    (current,) = added.elements[2:]
    assert type(current) is Current and current.variation is everything.current_variation
    (lag,) = disturbance()._replace(tau_time_constant=jnp.ones(3)).elements[2:]
    assert type(lag) is ThrusterLag and lag.rate_limit is None
    with pytest.raises(ValueError, match="tau_smoothing needs max_tau"):
        disturbance()._replace(tau_smoothing=jnp.ones(3))
    with pytest.raises(ValueError, match="waves must be a WaveParams, got WindParams"):
        everything._replace(waves=everything.wind)
    with pytest.raises(ValueError, match="unknown disturbance setting 'hs'"):
        disturbance()._replace(hs=1.0)


def test_a_tree_map_keeps_the_structure_and_the_views(everything):
    axes = jax.tree_util.tree_map(lambda _: 0, everything)
    assert isinstance(axes, DisturbanceParams)
    assert jax.tree_util.tree_structure(axes) == jax.tree_util.tree_structure(everything)
    assert axes.max_tau == 0 and isinstance(axes.element("limit"), ForceLimit)
    axes = axes._replace(waves=axes.waves._replace(omega=None))
    assert axes.waves.omega is None and axes.wind.speed == 0


class Loud(NamedTuple):
    force: jnp.ndarray
    channel = "noise"

    def earth_force(self, x):
        return Vec3(self.force, self.force, self.force)


def test_a_force_element_joins_a_recorded_force_that_exists():
    with pytest.raises(ValueError, match=r"Loud.channel must be one of \('d_m', 'd_s'\)"):
        disturbance(elements=(Loud(jnp.asarray(1.0)),))


def test_a_built_in_element_is_refused_where_registered_ones_go(everything):
    with pytest.raises(ValueError, match="ForceLimit is built in: pass it as max_tau="):
        disturbance(elements=(ForceLimit(jnp.ones(3)),))
    with pytest.raises(ValueError, match="current_variation needs current"):
        disturbance(current_variation=everything.current_variation)


def test_a_number_that_is_not_finite_is_named_as_its_setting(everything):
    cases = {
        "disturbance.ds_phase": everything._replace(ds_phase=jnp.full((3, 2), jnp.nan)),
        "disturbance.waves.omega": everything._replace(
            waves=everything.waves._replace(omega=everything.waves.omega.at[0].set(jnp.inf))),
        "disturbance.tau_rate_limit": everything._replace(tau_rate_limit=jnp.full(3, jnp.nan)),
        "disturbance.Push.force": everything._replace(
            elements=everything.elements[:8] + (Push(jnp.asarray(jnp.nan)),)
            + everything.elements[9:]),
    }  # fmt: skip
    everything.check_finite()
    for name, dist in cases.items():
        with pytest.raises(ValueError, match=f"^{name} must be finite"):
            dist.check_finite()
