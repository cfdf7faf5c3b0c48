"""Registered elements of every role: a command element (a deadband between the
controller and the thrusters) and a measurement element (a heading bias) written as
NamedTuples, registered with their tables in [actuators.<name>] and [sensors.<name>],
act in the one loop as the built-in ones do; an element of no role, or of two, and a
table in the wrong section are refused in one line."""

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.config.scenario import parse_scenario
from usvjax.elements import (
    ElementKind,
    check_elements,
    register_element,
)
from usvjax.elements import base as element_base
from usvjax.vec3 import Vec3, as_vec3


class Deadband(NamedTuple):
    """Commands below ``width`` per axis [N, N, N m] are not passed on."""

    width: jnp.ndarray

    def deliver(self, tau):
        return as_vec3(tau).map(lambda t, w: jnp.where(jnp.abs(t) < w, 0.0, t), tuple(self.width))

    def shortfall(self, tau):
        return as_vec3(tau).map(lambda t, w: (jnp.abs(t) < w).astype(t.dtype), tuple(self.width))


class HeadingBias(NamedTuple):
    """A compass that reads ``bias`` [rad] too far to starboard."""

    bias: jnp.ndarray

    def sample(self, k):
        zero = jnp.zeros_like(self.bias)
        return Vec3(zero, zero, self.bias), Vec3(zero, zero, zero)


def _deadband(table, context):
    return Deadband(jnp.asarray([float(w) for w in table["width"]]))


def _bias(table, context):
    return HeadingBias(jnp.asarray(float(table["rad"])))


@pytest.fixture
def registered():
    kinds = (ElementKind("deadband", frozenset({"width"}), _deadband, section="actuators"),
             ElementKind("heading_bias", frozenset({"rad"}), _bias, section="sensors"))  # fmt: skip
    for kind in kinds:
        register_element(kind)
    yield
    for kind in kinds:
        element_base.ELEMENTS.unregister(kind.name)


def test_a_heading_bias_offsets_the_true_heading_by_minus_the_bias():
    # C2's integral drives the measured heading onto the reference: the true one settles
    # at -bias from it
    b = 0.02
    kw = dict(dt=1e-2, t_final=30.0)
    biased = usvjax.simulate("C2", "SET1", dist=usvjax.disturbance(dm=False, ds=False,
                             elements=(HeadingBias(jnp.asarray(b)),)), **kw)  # fmt: skip
    e_psi = np.asarray(biased.history.e)[-500:, 2]
    assert np.mean(e_psi) == pytest.approx(-b, rel=0.05)
    plain = usvjax.simulate("C2", "SET1", dist=usvjax.disturbance(dm=False, ds=False), **kw)
    assert abs(np.mean(np.asarray(plain.history.e)[-500:, 2])) < 0.05 * b


SCENARIO = {
    "simulation": {"dt": 0.01, "t_final": 2.0},
    "trajectory": {"kind": "SET1"},
    "controllers": {"list": ["C2"]},
    "disturbance": {"dm": False, "ds": False},
}


def test_registered_tables_build_their_elements_and_the_loop_passes_the_command(registered):
    data = SCENARIO | {"actuators": {"deadband": {"width": [1e9, 0.0, 0.0]}},
                       "sensors": {"heading_bias": {"rad": 0.01}}}  # fmt: skip
    sc = parse_scenario(data)
    assert [type(el).__name__ for el in sc.dist.registered] == ["Deadband", "HeadingBias"]
    r = usvjax.simulate("C2", sc.trajectory, dist=sc.dist, dt=sc.dt, t_final=sc.t_final)
    tau, delivered = np.asarray(r.history.tau), np.asarray(r.history.tau_delivered)
    assert np.all(delivered[:, 0] == 0.0) and np.any(tau[:, 0] != 0.0)  # surge held back
    np.testing.assert_array_equal(delivered[:, 1:], tau[:, 1:])
    assert float(r.metrics.saturated_fraction[0]) == 1.0  # the shortfall is reported


@pytest.mark.parametrize(
    ("tables", "match"),
    [
        ({"actuators": {"deadband": {"width": [1, 1, 1], "hold": 2}}},
         r"unknown key\(s\) \['hold'\] in \[actuators.deadband\]"),
        ({"environment": {"deadband": {"width": [1, 1, 1]}}}, r"sits in \[actuators.deadband\]"),
        ({"sensors": {"deadband": {"width": [1, 1, 1]}}}, r"unknown key\(s\) \['deadband'\]"),
    ],
)  # fmt: skip
def test_a_table_in_the_wrong_place_is_refused_naming_it(registered, tables, match):
    with pytest.raises(ValueError, match=match):
        parse_scenario(SCENARIO | tables)


def test_an_element_plays_exactly_one_role():
    class Both(NamedTuple):
        w: float

        def deliver(self, tau):
            return tau

        def shortfall(self, tau):
            return tau

        def sample(self, k):
            return None

    class Neither(NamedTuple):
        w: float

    for bad in (Both(1.0), Neither(1.0)):
        with pytest.raises(ValueError, match="one of earth_force"):
            check_elements((bad,))
    assert check_elements((HeadingBias(0.1), Deadband((1.0, 1.0, 1.0))))


class MotorLag(NamedTuple):
    """A state element written outside the package: first-order actuators, the state
    the force they deliver (the built-in ThrusterLag without its rate limit)."""

    time_constant: jnp.ndarray

    def start(self, command):
        return as_vec3(command)

    def rate(self, command, state):
        return (as_vec3(command) - state).map(lambda d, T: d / T, tuple(self.time_constant))

    def output(self, state):
        return state


def _motor_lag(table, context):
    return MotorLag(jnp.asarray([float(t) for t in table["time_constant"]]))


@pytest.fixture
def motor_lag():
    kind = ElementKind("motor_lag", frozenset({"time_constant"}), _motor_lag, section="actuators")
    register_element(kind)
    yield
    element_base.ELEMENTS.unregister(kind.name)


@pytest.mark.parametrize("mode", [{}, {"mode": "sampled", "ts": 0.02}])
def test_a_registered_state_element_is_carried_and_integrated_as_the_built_in_lag(motor_lag, mode):
    """``[actuators.motor_lag]`` (registered here) against the built-in
    ``[actuators] time_constant``: the same equations in the loop's state give the same
    rollout to rounding; chained after the built-in lag, the hull gets the command later
    still (a second-order response)."""
    T = [0.3, 0.3, 0.5]
    base = SCENARIO | {"simulation": SCENARIO["simulation"] | mode}
    runs = {}
    registered = {"motor_lag": {"time_constant": T}}
    for name, act in (("built_in", {"time_constant": T}), ("registered", registered),
                      ("chained", {"time_constant": T} | registered)):  # fmt: skip
        sc = parse_scenario(base | {"actuators": act})
        runs[name] = usvjax.simulate("C2", sc.trajectory, dist=sc.dist, dt=sc.dt,
                                     t_final=sc.t_final, mode=sc.mode, history=True)  # fmt: skip
    built_in, registered = runs["built_in"].history, runs["registered"].history
    for field in ("e", "tau", "tau_delivered"):
        np.testing.assert_allclose(np.asarray(getattr(registered, field)),
                                   np.asarray(getattr(built_in, field)),
                                   rtol=1e-13, atol=1e-15)  # fmt: skip
    # how far the delivered force trails each run's own command
    lag_of = {k: np.abs(np.asarray(r.history.tau_delivered) - np.asarray(r.history.tau)).sum()
              for k, r in runs.items()}  # fmt: skip
    assert lag_of["built_in"] > 0 and lag_of["chained"] > 2 * lag_of["built_in"]
    chained = runs["chained"].history
    np.testing.assert_array_equal(np.asarray(chained.tau_delivered)[0], np.asarray(chained.tau)[0])
