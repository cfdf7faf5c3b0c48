"""First-order thrusters with a rate limit (usvjax.elements.actuators): the closed form of the lag,
limits never exceeded, both modes, gradients through the lag, scenario keys."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.cli import main
from usvjax.config.scenario import parse_scenario
from usvjax.elements.actuators import actuator_rate
from usvjax.vec3 import Vec3

T = 4.0
LIMIT = np.array([40.0, 40.0, 10.0])


def _run(mode="continuous", ts=None, **kw):
    dist = usvjax.disturbance(max_tau=LIMIT.tolist(), **kw)
    return usvjax.simulate("C2", "SET1", dist=dist, dt=2e-3, t_final=T, mode=mode, ts=ts)


def test_lag_of_a_held_command_is_the_exponential():
    """T a_dot + a = c: a(t) = c + (a0 - c) exp(-t / T), integrated by RK4 from the rate."""
    from usvjax.simulation.integrator import rk4_step

    c, Tc, dt = Vec3(10.0, -4.0, 2.0), jnp.array([0.5, 0.2, 1.0]), 1e-3
    a = Vec3(0.0, 0.0, 0.0)
    for k in range(1000):
        a, _ = rk4_step(lambda t, y: (actuator_rate(c, y, Tc), None), k * dt, a, dt)
    expected = np.array([10.0, -4.0, 2.0]) * (1 - np.exp(-1.0 / np.array([0.5, 0.2, 1.0])))
    np.testing.assert_allclose(np.asarray(jnp.asarray(a)), expected, rtol=1e-9)
    # the rate limit bounds the rate, the sign kept
    r = actuator_rate(c, a * 0.0, Tc, jnp.array([1.0, 1.0, 100.0]))
    np.testing.assert_allclose(np.asarray(jnp.asarray(r)), [1.0, -1.0, 2.0])


@pytest.mark.parametrize("mode, ts", [("continuous", None), ("sampled", 0.01)])
def test_delivered_force_lags_stays_inside_and_never_outruns_its_rate(mode, ts):
    rate = np.array([100.0, 100.0, 50.0])
    res = _run(mode, ts, time_constant=0.2, rate_limit=rate.tolist())
    h = res.history
    tau, delivered, t = np.asarray(h.tau), np.asarray(h.tau_delivered), np.asarray(h.t)
    assert np.all(np.abs(delivered) <= LIMIT * (1 + 1e-12))
    slope = np.abs(np.diff(delivered, axis=0)) / np.diff(t)[:, None]
    assert np.all(slope <= rate * (1 + 1e-9))
    assert np.all(slope.max(axis=0) > 0.5 * rate)  # the rate limit binds on every axis
    # it starts at the saturated command and then lags it
    np.testing.assert_allclose(delivered[0], np.clip(tau[0], -LIMIT, LIMIT), rtol=1e-12)
    assert np.max(np.abs(delivered - np.clip(tau, -LIMIT, LIMIT))) > 1.0
    without = _run(mode, ts)
    assert not np.allclose(res.metrics.miac, without.metrics.miac)


def test_a_fast_thruster_approaches_the_instant_one():
    instant = _run()
    fast = _run(time_constant=2e-3)
    slow = _run(time_constant=0.3)
    d_fast = np.abs(np.asarray(fast.metrics.miac) / np.asarray(instant.metrics.miac) - 1)
    d_slow = np.abs(np.asarray(slow.metrics.miac) / np.asarray(instant.metrics.miac) - 1)
    assert np.all(d_fast < 0.05) and np.all(d_slow > d_fast)


@pytest.mark.slow  # reverse mode through the thruster lag: ~18 s cold
def test_gradient_through_the_lag_matches_differences():
    traj = usvjax.get_trajectory("SET1")
    rollout = usvjax.make_rollout(usvjax.PID, traj, dt=2e-3, t_final=1.0)
    plant = usvjax.cybership2()
    eta0, eta_dot0 = usvjax.initial_state("SET1")
    gains = usvjax.PID.default_gains()

    def loss(log_T):
        dist = usvjax.disturbance(time_constant=0.1)._replace(
            tau_time_constant=jnp.exp(log_T) * jnp.ones(3)
        )
        return jnp.sum(rollout(gains, plant, plant, dist, eta0, eta_dot0).miac)  # fmt: skip

    x = jnp.log(0.1)
    g = jax.grad(loss)(x)
    h = 1e-5
    fd = (loss(x + h) - loss(x - h)) / (2 * h)
    assert float(g) > 0  # a slower thruster tracks worse
    np.testing.assert_allclose(float(g), float(fd), rtol=1e-4)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(rate_limit=10.0), "rate_limit needs time_constant"),
        (dict(time_constant=-0.1), "time_constant"),
        (dict(time_constant=[0.1, 0.1]), "time_constant"),
        (dict(time_constant=0.1, rate_limit=float("nan")), "rate_limit"),
    ],
)
def test_bad_thruster_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.disturbance(**kwargs)


def test_time_constant_below_the_step_is_refused():
    with pytest.raises(ValueError, match="below the RK4 step"):
        usvjax.simulate("C2", "SET1", dist=usvjax.disturbance(time_constant=1e-3), dt=2e-3,
                        t_final=0.1)  # fmt: skip


def test_scenario_keys(tmp_path, capsys):
    from pathlib import Path

    from usvjax.config.scenario import load_scenario

    shipped = load_scenario(Path(__file__).resolve().parents[2] / "scenarios" / "thruster_lag.toml")
    np.testing.assert_array_equal(shipped.dist.tau_time_constant, [0.05, 0.05, 0.1])
    assert shipped.mode.name == "sampled" and shipped.trajectory.name == "SET2"
    base = {"trajectory": {"kind": "SET1"}, "simulation": {"dt": 0.002, "t_final": 1.0}}
    s = parse_scenario({**base, "actuators": {"max_tau": 40.0, "time_constant": [0.1, 0.1, 0.2],
                                              "rate_limit": 200.0}})  # fmt: skip
    np.testing.assert_array_equal(s.dist.tau_time_constant, [0.1, 0.1, 0.2])
    np.testing.assert_array_equal(s.dist.tau_rate_limit, [200.0] * 3)
    for act, match in (({"time_constant": 0.001}, "below the RK4 step"),
                       ({"time_constant": "fast"}, r"\[actuators\] time_constant"),
                       ({"rate_limit": [1, 2]}, r"\[actuators\] rate_limit")):  # fmt: skip
        with pytest.raises(ValueError, match=match):
            parse_scenario({**base, "actuators": act})
    path = tmp_path / "bad.toml"
    path.write_text('[trajectory]\nkind = "SET1"\n[actuators]\nrate_limit = 5.0\n')
    assert main(["run", str(path), "--out", str(tmp_path / "o")]) == 2
    assert "rate_limit needs time_constant" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
