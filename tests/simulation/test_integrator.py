"""RK4: the tableau on a linear ODE, its stages looped or inlined, fitted convergence
order, and MIAC converged at the default dt."""

import functools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.simulation.integrator import rk4_step, rk4_step_with_breaks
from usvjax.simulation.modes import Continuous


def _ode(t, y):
    # time-varying and nonlinear, so a wrong stage time or weight shows; aux is f's
    # value at the stage, to check the step returns the first stage's
    x, v = y
    dx = {"x": v["v"], "t": jnp.cos(t)}
    return (dx, {"v": -jnp.sin(x["x"]) - 0.3 * v["v"] + jnp.sin(3.0 * t)}), t * x["x"]


@pytest.mark.parametrize("loop_stages", [False, True])
def test_rk4_step_is_the_classical_tableau(loop_stages):
    """y' = lam y: one step multiplies by 1 + z + z^2/2 + z^3/6 + z^4/24 (z = lam dt)."""
    lam, dt, y0 = -1.7, 0.1, jnp.asarray([1.0, -2.0])
    y1, _ = rk4_step(lambda t, y: (lam * y, None), 0.0, y0, dt, loop_stages)
    z = lam * dt
    np.testing.assert_allclose(y1, y0 * (1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24), rtol=1e-15)


def test_the_stages_loop_on_cpu_for_one_rollout_or_without_boundaries():
    from usvjax.backend import loops_stages

    assert loops_stages("cpu", False) and loops_stages("cpu", True, single=True)
    assert not loops_stages("cpu", True) and not loops_stages("generic", False)
    assert not loops_stages("generic", True, single=True)
    with pytest.raises(ValueError, match="'tpu'"):
        loops_stages("tpu", False)


def test_simulate_builds_one_rollout_with_boundaries_and_looped_stages():
    from usvjax.simulation.simulate import _block_program, _compiled

    # the jitted functions only, nothing traced or compiled
    structure = usvjax.get_trajectory("SET1").structure()
    fn = _compiled(controller=usvjax.get_controller("C2"), dt=1e-2, t_final=1.0,
                   trajectory=structure, mode=Continuous(), ts=None, threshold=1e3,
                   allow_float32=False)  # fmt: skip
    block, _ = _block_program(usvjax.get_controller("C2"), structure.with_horizon(40.96), 1e-2,
                              Continuous(), 1e3, False)  # fmt: skip
    for rollout in (fn.__wrapped__, block.__wrapped__.__self__):
        assert rollout.single and rollout.fusion_boundaries
    assert block.__wrapped__.__self__.history


def test_looped_stages_equal_inlined_stages():
    """The same arithmetic: equal to rounding over a step, a split step, and a gradient."""
    y0 = ({"x": jnp.asarray([0.4, -1.2]), "t": jnp.zeros(2)}, {"v": jnp.asarray([0.1, 2.0])})
    for t, dt, bps in ((0.3, 0.05, ()), (0.3, 0.05, (0.33,)), (0.0, 0.2, (0.0, 0.1))):
        inl = rk4_step_with_breaks(_ode, jnp.asarray(t), y0, dt, bps, False)
        looped = functools.partial(rk4_step_with_breaks, _ode, dt=dt, breakpoints=bps)
        loo = jax.jit(lambda t, y, f=looped: f(t=t, y=y, loop_stages=True))(jnp.asarray(t), y0)
        for a, b in zip(jax.tree.leaves(inl), jax.tree.leaves(loo), strict=True):
            np.testing.assert_allclose(b, a, rtol=1e-14, atol=1e-16)
        # aux is f at the step's start
        np.testing.assert_allclose(loo[1], t * y0[0]["x"], rtol=1e-15)

    def loss(y, loop_stages):
        for k in range(3):
            y, _ = rk4_step(_ode, 0.05 * k, y, 0.05, loop_stages)
        return jnp.sum(y[0]["x"] ** 2 + y[1]["v"])

    g_inl, g_loo = jax.grad(loss)(y0, False), jax.grad(loss)(y0, True)
    for a, b in zip(jax.tree.leaves(g_inl), jax.tree.leaves(g_loo), strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-15)


def _final_pose(dt, t_final=2.0):
    res = usvjax.simulate("C2", "SET1", dt=dt, t_final=t_final, history=True)
    return np.asarray(res.history.eta[-1])


def test_rk4_fitted_order_is_four():
    """C2 on SET1 with both disturbances is a smooth ODE: the slope must be 4 +- 0.3."""
    dts = np.array([0.02, 0.01, 0.005, 0.0025])
    reference = _final_pose(0.02 / 64)
    errors = np.array([np.max(np.abs(_final_pose(dt) - reference)) for dt in dts])
    slope = np.polyfit(np.log(dts), np.log(errors), 1)[0]
    assert abs(slope - 4.0) < 0.3, (slope, errors)


def _miac(ctrl, traj, dt):
    return np.asarray(usvjax.simulate(ctrl, traj, dt=dt, history=False).metrics.miac)


def _assert_converged(ctrl, traj):
    coarse, fine = _miac(ctrl, traj, 1e-3), _miac(ctrl, traj, 5e-4)
    rel = np.abs(coarse / fine - 1)
    assert np.all(rel < 1e-3), rel


@pytest.mark.slow  # dt convergence, C4 at two step sizes: ~22 s cold
def test_miac_converged_at_default_dt_c4_set1():
    _assert_converged("C4", "SET1")


@pytest.mark.slow
@pytest.mark.parametrize(
    "ctrl,traj", [(c, t) for c in ("C2", "C3", "C4") for t in ("SET1", "SET2")]
)
def test_miac_converged_at_default_dt(ctrl, traj):
    _assert_converged(ctrl, traj)
