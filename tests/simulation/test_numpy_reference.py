"""The JAX rollouts against the independent NumPy loop in benchmarks/numpy_loop.py.

Tolerance: 1e-8 relative on MIAC per axis, at the same dt, against the NumPy loop in the
same (error) coordinates (observed: ~1e-13). Against the pose-coordinates loop, a
different RK4 discretisation of the same ODE, where the right-hand side is smooth:
1e-10 (observed <= 3e-11); see benchmarks/numpy_loop.py for where it is not.
"""

import numpy as np
import pytest

import usvjax
from benchmarks.numpy_loop import Sim

CASES = [(c, tr) for c in ("C2", "C3", "C4") for tr in ("SET1", "SET2")]


def _jax_miac(ctrl, traj, dt, t_final, **kw):
    res = usvjax.simulate(ctrl, traj, dt=dt, t_final=t_final, history=False, **kw)
    assert not bool(res.metrics.diverged)
    return np.asarray(res.metrics.miac)


@pytest.mark.parametrize("ctrl,traj", CASES)
def test_miac_matches_numpy_short_horizon(ctrl, traj):
    # SET2 to 14 s crosses the first joint T1 = 10 (line to arc).
    t_final = 5.0 if traj == "SET1" else 14.0
    ref, _ = Sim(ctrl, traj, coordinates="error").run_continuous(2e-3, t_final)
    np.testing.assert_allclose(_jax_miac(ctrl, traj, 2e-3, t_final), ref, rtol=1e-8, atol=0)


@pytest.mark.parametrize("ctrl,traj", [("C2", "SET1"), ("C2", "SET2"), ("C3", "SET1")])
def test_error_coordinates_keep_pose_coordinates_numbers_where_smooth(ctrl, traj):
    t_final = 5.0 if traj == "SET1" else 14.0
    ref, _ = Sim(ctrl, traj, coordinates="pose").run_continuous(2e-3, t_final)
    np.testing.assert_allclose(_jax_miac(ctrl, traj, 2e-3, t_final), ref, rtol=1e-10, atol=0)


@pytest.mark.slow
@pytest.mark.parametrize("ctrl,traj", CASES)
def test_miac_matches_numpy_full_horizon(ctrl, traj):
    sim = Sim(ctrl, traj, coordinates="error")
    ref, _ = sim.run_continuous(2e-3, usvjax.get_trajectory(traj).t_final)
    np.testing.assert_allclose(_jax_miac(ctrl, traj, 2e-3, None), ref, rtol=1e-8, atol=0)


@pytest.mark.parametrize("ctrl", ["C2", "C4"])
def test_sampled_mode_matches_numpy(ctrl):
    ref, _ = Sim(ctrl, "SET1", coordinates="error").run_sampled(1e-3, 1e-2, 3.0)
    with pytest.warns(UserWarning, match="chattering") if ctrl == "C4" else _nullcontext():
        got = _jax_miac(ctrl, "SET1", 1e-3, 3.0, mode="sampled", ts=1e-2)
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=0)


def test_disturbance_switches_match_numpy():
    ref, _ = Sim("C3", "SET1", dm=False, ds=True, coordinates="error").run_continuous(2e-3, 3.0)
    got = _jax_miac("C3", "SET1", 2e-3, 3.0, dist=usvjax.disturbance(dm=False))
    np.testing.assert_allclose(got, ref, rtol=1e-8, atol=0)


class _nullcontext:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False
