"""Measurement delay in sampled mode (usvjax.simulation.modes.Sampled(ts, delay)): the controller at
t_k sees the state of t_{k-d}, against the reference at t_k; scenario keys."""

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax import Controller, ControllerOutput
from usvjax.config.scenario import parse_scenario
from usvjax.simulation.modes import Sampled
from usvjax.vec3 import as_vec3


class _NoState(NamedTuple):
    pass


class _Gain(NamedTuple):
    k: jnp.ndarray


def _probe_law(ctx, gains, model, state, ref, e, e_dot):
    # a stateless law whose output is what it sees: tau = -k (e + e_dot) componentwise
    e, e_dot = as_vec3(e), as_vec3(e_dot)
    return ControllerOutput((e + e_dot) * (-gains.k)), _NoState()


PROBE = Controller(
    name="probe", description="tau = -k (e + e_dot)", init=lambda *a: _NoState(),
    law=_probe_law, default_gains=lambda k=20.0: _Gain(jnp.asarray(k)),
    validate_gains=lambda g: g,
)  # fmt: skip


def _history(delay, t_final=2.0):
    return usvjax.simulate(PROBE, "SET2", dt=2e-3, t_final=t_final, mode=Sampled(0.01, delay),
                           check_dt=False).history  # fmt: skip


def test_zero_delay_is_plain_sampled_bitwise():
    a = usvjax.simulate("C2", "SET1", dt=2e-3, t_final=1.0, mode=Sampled(0.01, 0))
    b = usvjax.simulate("C2", "SET1", dt=2e-3, t_final=1.0, mode="sampled", ts=0.01)
    for x, y in zip(a.metrics, b.metrics, strict=True):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))


@pytest.mark.parametrize("d", [1, 3])
def test_the_controller_sees_the_state_d_samples_ago(d):
    h = _history(d)
    e, eta_d = np.asarray(h.e), np.asarray(h.eta_d)
    ref = usvjax.get_trajectory("SET2")
    t = np.asarray(h.t)
    eta_d_dot = np.stack([np.asarray(jnp.asarray(ref(tt).eta_d_dot)) for tt in t])
    e_dot = np.asarray(h.eta_dot) - eta_d_dot
    tau = np.asarray(h.tau)
    for k in (0, d - 1, d, d + 7, len(t) - 2):
        j = max(k - d, 0)
        seen = (e[j] + eta_d[j] - eta_d[k]) + (e_dot[j] + eta_d_dot[j] - eta_d_dot[k])
        np.testing.assert_allclose(tau[k], -20.0 * seen, rtol=1e-9, atol=1e-9, err_msg=str(k))
    # and not what it would see without the delay
    k = d + 7
    assert not np.allclose(tau[k], -20.0 * (e[k] + e_dot[k]), rtol=1e-6)


@pytest.mark.slow  # reverse mode through the delay line: ~21 s cold
def test_a_longer_delay_tracks_worse_and_the_gradient_flows():
    traj = usvjax.get_trajectory("SET1")
    plant = usvjax.cybership2()
    eta0, eta_dot0 = usvjax.initial_state("SET1")
    miac = []
    for d in (0, 1, 2):
        run = usvjax.make_rollout(usvjax.PID, traj, dt=2e-3, t_final=2.0, mode=Sampled(0.01, d))

        def loss(kp, run=run):
            gains = usvjax.PID.default_gains()._replace(Kp=kp * jnp.ones(3))
            return jnp.sum(run(gains, plant, plant, usvjax.disturbance(), eta0, eta_dot0).miac)

        kp = float(usvjax.PID.default_gains().Kp[0])
        miac.append(float(loss(kp)))
        if d == 2:
            g = float(jax.grad(loss)(kp))
            fd = float((loss(kp + 1e-3) - loss(kp - 1e-3)) / 2e-3)
            np.testing.assert_allclose(g, fd, rtol=1e-4)
    assert miac[0] < miac[1] < miac[2]


@pytest.mark.parametrize("delay", [-1, 1.5, True])
def test_bad_delay(delay):
    with pytest.raises(ValueError, match="delay"):
        Sampled(0.01, delay)


def test_scenario_key():
    base = {"trajectory": {"kind": "SET1"}}
    s = parse_scenario({**base, "simulation": {"mode": "sampled", "ts": 0.01},
                        "sensors": {"delay": 0.03}})  # fmt: skip
    assert s.mode == usvjax.Sampled(0.01, 3) and s.dist.noise is None
    for sim, sensors, match in (
        ({}, {"delay": 0.02}, "needs mode = 'sampled'"),
        ({"mode": "sampled", "ts": 0.01}, {"delay": 0.015}, "whole multiple of ts"),
        ({"mode": "sampled", "ts": 0.01}, {"delay": -0.01}, "delay must be > 0"),
    ):
        with pytest.raises(ValueError, match=match):
            parse_scenario({**base, "simulation": sim, "sensors": sensors})
