"""Structure static, values traced: editing a value a user edits compiles nothing.

Counted through JAX's compilation events (``/jax/core/compile/backend_compile_duration``,
one per XLA compilation, cache hits included), so a value that slipped into the program
as a constant fails here whatever the timing.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tests.compiles import compiled
from tests.compiles import compiles as _compiles
from usvjax.elements.sensors import sensor_noise
from usvjax.elements.waves import wave_components
from usvjax.simulation.stability import closed_loop_eigenvalues

pytestmark = pytest.mark.usefixtures("no_stored_results")  # conftest.py: counts below


def _dist(hs=0.05, seed=1, eta_std=0.001):
    return usvjax.disturbance(
        waves=wave_components(hs, 1.2, 0.3, 23.8, seed, n=8),
        noise=sensor_noise(eta_std, 0.0, seed), current=(0.1, 0.5),
    )  # fmt: skip


@pytest.fixture(scope="module")
def base():
    """One sampled C4 rollout at sea (waves, current, noise) on SET2, compiled once."""
    kw = {"dt": 2e-3, "t_final": 0.1, "mode": "sampled", "ts": 0.01}
    run = lambda **over: usvjax.simulate("C4", "SET2", **(kw | over), history=False)  # noqa: E731
    run(dist=_dist())
    return run


@pytest.mark.parametrize(
    "edit",
    [
        pytest.param(lambda: {"gains": usvjax.smc_gains(Kv=90.0, xi=80.0)}, id="gains"),
        pytest.param(
            lambda: {"plant": usvjax.make_vessel("cybership2", m=25.0)},
            id="vessel coefficient",
        ),  # fmt: skip
        pytest.param(
            lambda: {"model": usvjax.make_vessel("cybership2", X_u=-0.9)},
            id="model coefficient",
        ),  # fmt: skip
        pytest.param(lambda: {"dist": _dist(hs=0.08)}, id="wave height"),
        pytest.param(lambda: {"dist": _dist(seed=7)}, id="seeds"),
        pytest.param(lambda: {"dist": _dist(eta_std=0.003)}, id="sensor noise"),
        pytest.param(
            lambda: {"eta0": [15.2, 0.1, 1.6], "eta_dot0": [0.0, 4.9, 0.01]}, id="initial state"
        ),  # fmt: skip
    ],
)
def test_editing_a_value_compiles_nothing(base, edit):
    assert _compiles(lambda: base(dist=_dist(), **edit()) if "dist" not in edit()
                     else base(**edit())) == 0  # fmt: skip


def test_a_weakly_typed_value_compiles_no_program_again(base):
    # jnp.asarray(25.0) is weakly typed where the preset holds a float64 array: the
    # edge makes it strong, so neither the rollout nor the step-size check compiles
    # again (an eager conversion of the value may compile, once per process)
    plant = usvjax.cybership2()._replace(m=jnp.asarray(25.0), X_u=-0.7)
    assert _compiles(lambda: base(dist=_dist(), plant=plant), "unnamed") == 0
    assert _compiles(lambda: base(dist=_dist(), plant=plant, model=plant), "jacobian") == 0


def test_the_step_size_check_compiles_once_per_controller():
    gains, v = usvjax.pid_gains(), usvjax.cybership2()
    closed_loop_eigenvalues("C2", "SET1", gains, v)  # may compile
    mission = usvjax.waypoint_trajectory([[0.0, 0.0], [10.0, 0.0], [10.0, 8.0]], 1.0, 2.0)
    for trajectory in ("SET2", mission):
        check = lambda t=trajectory: closed_loop_eigenvalues("C2", t, gains, v)  # noqa: E731
        # the Jacobian is the controller's; a new trajectory compiles its reference at 0
        before = compiled()
        assert _compiles(check, "jacobian") == 0
        assert compiled() - before <= 1


_LEGS = [[0.0, 0.0], [10.0, 0.0], [10.0, 8.0], [2.0, 12.0]]


def _mission(points):
    return usvjax.waypoint_trajectory(points, 1.0, 2.0, name="edit loop")


def test_moving_a_waypoint_compiles_nothing_and_is_the_new_path():
    kw = {"dt": 5e-3, "t_final": 1.0, "history": False}
    first = usvjax.simulate("C2", _mission(_LEGS), **kw)  # compiles (once per structure)
    moved = [[0.0, 0.0], [10.5, -0.3], [10.0, 8.0], [2.0, 12.0]]  # same count, same t_final
    assert _compiles(lambda: usvjax.simulate("C2", _mission(moved), **kw).metrics) == 0
    # the numbers are the moved path's: a rollout compiled with them as constants agrees
    traced = usvjax.simulate("C2", _mission(moved), **kw).metrics
    # built as simulate builds one rollout (single=True), so that the one difference is
    # the path's numbers as constants
    whole = usvjax.make_rollout("C2", _mission(moved), dt=5e-3, t_final=1.0, single=True)
    v, tr = usvjax.cybership2(), _mission(moved)
    const = jax.jit(whole)(usvjax.pid_gains(), v, v, usvjax.disturbance(),
                           jnp.asarray(tr.eta0), jnp.asarray(tr.eta_dot0))  # fmt: skip
    assert jnp.array_equal(traced.miac, const.miac)
    assert not jnp.array_equal(traced.miac, first.metrics.miac)


def test_a_structure_without_its_values_refuses_to_run():
    structure = _mission(_LEGS).structure().with_horizon(5.0)
    other = _mission([[1.0, 0.0], [11.0, 0.0], [10.0, 9.0], [2.0, 13.0]])
    assert structure == other.structure().with_horizon(5.0)
    assert _mission(_LEGS) != other  # the whole trajectories differ by value
    with pytest.raises(ValueError, match="bind"):
        structure(0.0)


def test_the_horizon_of_a_metrics_only_run_compiles_nothing_and_is_that_run():
    kw = {"dt": 5e-3, "mode": "sampled", "ts": 0.01, "history": False, "traced_horizon": True}
    usvjax.simulate("C4", "SET2", t_final=0.5, **kw)  # compiles once
    for t_final in (0.37, 2.56, 2.57):  # inside one chunk, a chunk's end, past it

        def run(t=t_final):
            return usvjax.simulate("C4", "SET2", t_final=t, **kw).metrics

        assert _compiles(run) == 0
        traced = run()
        scanned = usvjax.simulate("C4", "SET2", t_final=t_final, dt=5e-3, mode="sampled",
                                  ts=0.01, history=True, traced_horizon=False).metrics  # fmt: skip
        for name in ("miac", "mean_abs_tau", "max_abs_e"):
            np.testing.assert_allclose(getattr(traced, name), getattr(scanned, name),
                                       rtol=1e-12, err_msg=f"{name} at {t_final}")  # fmt: skip


def test_the_horizon_of_a_history_run_compiles_nothing_and_is_that_run():
    # the grid and horizons of the metrics-only test above, whose reference runs (the
    # horizon as structure, one scan) this test's compare with: 0.01 s periods
    kw = {"dt": 5e-3, "mode": "sampled", "ts": 0.01}
    usvjax.simulate("C4", "SET2", t_final=0.5, **kw)  # compiles once, for every horizon
    for t_final in (0.37, 2.56, 2.57):

        def run(t=t_final):
            return usvjax.simulate("C4", "SET2", t_final=t, **kw)

        assert _compiles(run) == 0, t_final
        blocks = run()
        roll = usvjax.make_rollout("C4", "SET2", t_final=t_final, history=True, **kw)
        v, (e0, ed0) = usvjax.cybership2(), usvjax.initial_state("SET2")
        scanned = jax.jit(roll)(usvjax.smc_gains(), v, v, usvjax.disturbance(), e0, ed0)
        n = round(t_final / 0.01)
        assert blocks.history.t.shape == scanned[1].t.shape == (n + 1,)
        np.testing.assert_array_equal(blocks.history.t, scanned[1].t)
        leaves = zip(jax.tree_util.tree_flatten_with_path(tuple(blocks))[0],
                     jax.tree_util.tree_leaves(scanned), strict=True)  # fmt: skip
        for (path, a), b in leaves:
            where = f"{jax.tree_util.keystr(path)} at {t_final}"
            np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, err_msg=where)


def test_editing_a_variation_draws_with_the_same_program():
    from usvjax.elements.sea_variation import SeaVariation
    from usvjax.experiments.variation import VariationSpec, sample

    def spec(r, hs, speed, level, **kw):
        sea = SeaVariation(sea_states=[(0.0, 1.0), (hs, 1.3)], wave_components=8,
                           current_speed=[0.0, speed], eta_std=0.004,
                           noise_level=level)  # fmt: skip
        return VariationSpec(r, sea=sea, **kw)

    v, (e0, ed0) = usvjax.cybership2(), usvjax.initial_state("SET1")
    # one program for the draw (a sea of this shape is this test's own)
    assert _compiles(lambda: sample(spec(0.0, 0.05, 0.1, 1.0), v, e0, ed0, 3, np.arange(6))) == 1
    first = sample(spec(0.0, 0.05, 0.1, 1.0), v, e0, ed0, 3, np.arange(6))
    heavier, moved = v._replace(m=v.m * 1.5), np.asarray(e0) + 1.0
    edited = spec(0.2, 0.08, 0.2, [0.5, 1.0], per_coefficient={"m": 0.05}, ds_scale=2.0,
                  eta0_offset=(0.1, 0.1, 0.0))  # fmt: skip
    assert _compiles(lambda: sample(edited, heavier, moved, ed0, 4, np.arange(6))) == 0
    second = sample(edited, heavier, moved, ed0, 4, np.arange(6))
    # the edits took effect: no spread draws the nominal, a positive one random phases
    np.testing.assert_array_equal(first.plant.m, np.full(6, v.m))
    np.testing.assert_array_equal(first.dist.ds_phase, np.zeros((6, 3, 2)))
    assert np.all(np.abs(np.asarray(second.plant.m) / (1.5 * float(v.m)) - 1) <= 0.05)
    assert np.ptp(np.asarray(second.dist.ds_phase)) > 1.0
    assert np.all(np.asarray(second.dist.ds_scale) >= 2.0 * 0.8)
    assert np.ptp(np.asarray(second.eta0)[:, 0]) > 0 and np.all(np.asarray(second.eta0)[:, 0] > 0)
    # the second sea state's variance (H_s^2 / 16) moved with its H_s
    amp = np.asarray(second.dist.waves.amplitude)[1]  # sample 1 meets sea state 1
    np.testing.assert_allclose(0.5 * np.sum(amp**2), 0.08**2 / 16, rtol=0.3)
    speeds = np.hypot(*np.asarray(second.dist.current)[:, :2].T)
    assert np.all(speeds <= 0.2) and np.max(speeds) > 0.1


def test_a_traced_horizon_with_a_history_is_refused():
    with pytest.raises(ValueError, match="traced_horizon runs metrics only.*Rollout.block"):
        usvjax.make_rollout("C2", "SET1", dt=1e-2, t_final=1.0, history=True,
                            traced_horizon=True)  # fmt: skip
