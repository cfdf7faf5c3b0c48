"""The rollouts against ``scipy.integrate.solve_ivp`` at rtol 1e-10 (slow set).

The right-hand side is the independent NumPy loop's (``benchmarks/numpy_loop.py``, no
shared code), integrated by DOP853 piece by piece between SET2's joints, so neither the
equations nor the integrator are usvjax's. MIAC (48) is then the trapezoid mean of |e|
on the same grid t_k = k dt, from the dense output.

Tolerances (observed at dt = 1e-3, float64): C2 is smooth, so RK4 is within 2e-12 of
the reference on both trajectories (1e-10 asked); C4's sat (23) has kinks where |s|
leaves the boundary layer, which cost RK4 its order locally: 4.8e-8 on SET1 and 4.3e-5
on SET2, whose joints kick s out of the layer (1e-6 and 4e-4 asked).
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import usvjax
from benchmarks.numpy_loop import Sim, T, trapezoid_miac

DT = 1e-3


def _reference_miac(ctrl, traj, t_final):
    sim = Sim(ctrl, traj)
    grid = np.arange(int(round(t_final / DT)) + 1) * DT
    joints = [b for b in T[1:] if 0 < b < t_final] if traj == "SET2" else []
    edges = [0.0, *joints, t_final]
    x, abs_e = sim.initial(), []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        sol = solve_ivp(
            lambda t, y: sim.rhs(t, y)[0], (a, b), x, method="DOP853", rtol=1e-10, atol=1e-12,
            dense_output=True,
        )  # fmt: skip
        assert sol.success, sol.message
        last = b == t_final
        for t in grid[(grid >= a) & ((grid < b) | last)]:
            abs_e.append(np.abs(sim.rhs(t, sol.sol(t))[1]))
        x = sol.y[:, -1]
    return trapezoid_miac(np.array(abs_e))


@pytest.mark.slow
@pytest.mark.parametrize(
    "ctrl,traj,t_final,rtol",
    [
        ("C2", "SET1", 5.0, 1e-10),
        ("C4", "SET1", 5.0, 1e-6),
        # past SET2's first joint T1 = 10, a grid point at this dt
        ("C2", "SET2", 14.0, 1e-10),
        ("C4", "SET2", 14.0, 4e-4),
    ],
)
def test_miac_matches_solve_ivp(ctrl, traj, t_final, rtol):
    got = usvjax.simulate(ctrl, traj, dt=DT, t_final=t_final, history=False).metrics.miac
    np.testing.assert_allclose(np.asarray(got), _reference_miac(ctrl, traj, t_final), rtol=rtol)
