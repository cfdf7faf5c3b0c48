"""RK4: fitted convergence order, and MIAC converged at the default dt."""

import numpy as np
import pytest

import usvjax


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
