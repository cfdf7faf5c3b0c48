"""The sea in the variation model (usvjax/elements/sea_variation.py): sea states stratified by
index, wave/current/noise draws reproducible per sample and within their ranges, a calm
"sea" that changes no bit, the rollouts' own time-in-saturation count against the
history's, and a sweep and a robust tuning run over sea states."""

import json

import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tuning.loss import TuningSetup, draw_batch, make_loss
from tuning.optimise import AdamConfig, _jitted_value_and_grad, adam_tune
from tuning.space import GainSpace
from usvjax.cli import main
from usvjax.config.gains import resolve_gains
from usvjax.elements.sea_variation import SeaVariation, sea_state_of
from usvjax.experiments.sweep import SweepConfig, load_results, run_sweep
from usvjax.experiments.variation import VariationSpec, sample

NOMINAL = usvjax.cybership2()
ETA0, ETA_DOT0 = usvjax.initial_state("SET1")
SEA = SeaVariation(
    sea_states=[(0.0, 1.0), (0.05, 1.2), (0.1, 1.5)],
    current_speed=[0.02, 0.1],
    eta_std=[0.004, 0.004, 0.002],
    eta_dot_std=0.001,
    noise_level=[0.5, 1.0],
)


def _draw(spec, indices, fixed=None):
    return sample(spec, NOMINAL, ETA0, ETA_DOT0, 3, jnp.asarray(indices), fixed)


@pytest.fixture(scope="module")
def drawn():
    return _draw(VariationSpec(0.1, sea=SEA), np.arange(60))


def test_sea_states_are_stratified_by_index(drawn):
    state = np.asarray(sea_state_of(SEA, drawn.index))
    np.testing.assert_array_equal(state, np.arange(60) % 3)
    # each sample's realisation holds its sea state's variance H_s^2 / 16 (the bins'
    # random frequencies move it by a few per cent at 100 components)
    variance = 0.5 * np.sum(np.asarray(drawn.dist.waves.amplitude) ** 2, axis=1)
    hs = np.array([0.0, 0.05, 0.1])[state]
    np.testing.assert_allclose(variance[hs > 0], hs[hs > 0] ** 2 / 16, rtol=0.05)
    assert np.all(variance[hs == 0] == 0)
    # one frequency grid for every sample, K n components, non-zero only in the
    # sample's own sea state's block, whose phases are the sample's own
    waves = drawn.dist.waves
    omega, amp = np.asarray(waves.omega), np.asarray(waves.amplitude)
    assert omega.shape == (60, 300) and np.all(omega == omega[:1])
    block = np.arange(300) // 100
    for i in range(60):
        assert np.all(amp[i, block != state[i]] == 0)
        assert np.all(amp[i, block == state[i]] > 0) or hs[i] == 0
    cos_phase = np.asarray(waves.cos_phase)
    assert not np.allclose(cos_phase[1, block == 1], cos_phase[4, block == 1])
    # the Froude-Krylov load m g k a, with k = w^2 / g, on the sample's own hull mass
    ok = amp > 0
    mass = np.broadcast_to(np.asarray(drawn.plant.m)[:, None], amp.shape)
    force = np.asarray(waves.force)
    np.testing.assert_allclose(force[ok] / (amp[ok] * omega[ok] ** 2), mass[ok], rtol=1e-12)
    assert np.all(force[~ok] == 0)


def test_draws_lie_in_their_ranges_and_directions_cover_the_circle(drawn):
    current = np.asarray(drawn.dist.current)
    speed = np.hypot(current[:, 0], current[:, 1])
    assert np.all((speed >= 0.02 - 1e-15) & (speed <= 0.1 + 1e-15)) and np.ptp(speed) > 0.05
    assert np.all(current[:, 2] == 0)
    # uniform directions: the mean resultant length of 60 draws is small
    for d in (current[:, :2] / speed[:, None], np.asarray(drawn.dist.waves.direction)):
        assert np.hypot(*d.mean(axis=0)) < 0.35
    level = np.asarray(drawn.dist.noise.eta_std)[:, 0] / 0.004
    assert np.all((level >= 0.5) & (level <= 1.0))
    np.testing.assert_allclose(np.asarray(drawn.dist.noise.eta_dot_std),
                               np.broadcast_to(0.001 * level[:, None], (60, 3)))  # fmt: skip
    # two samples never share a noise key
    keys = {tuple(k) for k in np.asarray(drawn.dist.noise.key).tolist()}
    assert len(keys) == 60


def test_fixed_directions_are_honoured():
    sea = SeaVariation(sea_states=[(0.1, 1.5)], wave_direction_deg=90.0, current_speed=0.1,
                       current_direction_deg=180.0)  # fmt: skip
    s = _draw(VariationSpec(0.1, sea=sea), np.arange(4))
    np.testing.assert_allclose(np.asarray(s.dist.waves.direction), [[0.0, 1.0]] * 4, atol=1e-15)
    np.testing.assert_allclose(np.asarray(s.dist.current), [[-0.1, 0.0, 0.0]] * 4, atol=1e-15)


def test_any_subset_draws_the_same_members_and_the_rest_is_unchanged(drawn):
    part = _draw(VariationSpec(0.1, sea=SEA), [41, 7])
    for a, b in zip(
        jax_leaves(part), jax_leaves(jax_take(drawn, [41, 7])), strict=True
    ):  # fmt: skip
        np.testing.assert_array_equal(a, b)
    # the plants, d_s phases and initial states do not depend on the sea
    calm = _draw(VariationSpec(0.1), np.arange(60))
    for a, b in zip(jax_leaves(calm.plant), jax_leaves(drawn.plant), strict=True):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(calm.dist.ds_phase, drawn.dist.ds_phase)
    np.testing.assert_array_equal(calm.eta0, drawn.eta0)


def jax_leaves(tree):
    import jax

    return [np.asarray(x) for x in jax.tree_util.tree_leaves(tree)]


def jax_take(tree, rows):
    import jax

    return jax.tree_util.tree_map(lambda x: np.asarray(x)[np.asarray(rows)], tree)


@pytest.mark.slow  # six rollout programs: ~30 s cold
def test_silent_sensors_and_a_calm_sea_change_only_the_last_place():
    """Noise at level 0 and H_s = 0 waves enter the loop as exact zeros, but each is
    another program, whose longer expression lets XLA contract the arithmetic
    differently (fused multiply-adds): the same MIAC to a few units in the last place,
    while a real noise and a real sea move it by far more."""
    rollout = usvjax.make_rollout("C4", "SET1", dt=5e-3, t_final=4.0)
    gains = resolve_gains("C4", None)

    def miac(sea):
        one = jax_take(_draw(VariationSpec(0.1, sea=sea), [0]), 0)
        return np.asarray(rollout(gains, _vessel(one.plant), NOMINAL, _dist(one.dist),
                                  one.eta0, one.eta_dot0).miac)  # fmt: skip

    clean = miac(None)
    silent = miac(SeaVariation(eta_std=0.01, noise_level=0.0))
    np.testing.assert_allclose(silent, clean, rtol=1e-14, atol=0)
    np.testing.assert_allclose(miac(SeaVariation(sea_states=[(0.0, 1.0)])), clean, rtol=1e-12)
    # and a real noise and a real sea do change the numbers
    noisy = miac(SeaVariation(eta_std=0.01, noise_level=1.0))
    assert np.all(np.abs(noisy / clean - 1) > 1e-6)
    assert np.all(np.abs(miac(SeaVariation(sea_states=[(0.1, 1.5)])) / clean - 1) > 1e-3)


def _vessel(plant):
    return usvjax.VesselParams(*(jnp.asarray(x) for x in plant))


def _dist(dist):
    import jax

    return jax.tree_util.tree_map(jnp.asarray, dist)


@pytest.mark.parametrize("mode", ["continuous", "sampled"])
def test_the_rollouts_saturation_count_is_the_historys(mode):
    """Metrics.saturated_fraction counts the N steps whose command exceeds max_tau: the
    history's records 0..N-1 (sampled: the held commands, one record per period)."""
    limit = np.array([2.0, 2.0, 0.5])
    res = usvjax.simulate("C2", "SET1", dist=usvjax.disturbance(max_tau=limit), dt=2e-3,
                          t_final=6.0, mode=mode, ts=0.01 if mode == "sampled" else None,
                          history=True)  # fmt: skip
    tau = np.asarray(res.history.tau)[:-1]
    expected = np.mean(np.abs(tau) > limit, axis=0)
    assert np.all(expected > 0) and np.all(expected < 1)
    np.testing.assert_allclose(np.asarray(res.metrics.saturated_fraction), expected, rtol=1e-12)
    free = usvjax.simulate("C2", "SET1", dt=2e-3, t_final=1.0)
    np.testing.assert_array_equal(np.asarray(free.metrics.saturated_fraction), 0.0)


#: SET1 with thrust limits, shortened: the sweep's actuators come from [actuators].
LIMITED = {
    "simulation": {"dt": 0.005, "t_final": 6.0},
    "trajectory": {"kind": "SET1"},
    "actuators": {"max_tau": [2.0, 2.0, 0.5]},
    "controllers": {"list": ["C2", "C4"]},
}


@pytest.mark.slow  # an end-to-end sweep at sea: ~23 s cold
def test_a_sweep_over_sea_states_reports_each_with_its_saturation(tmp_path):
    sea = SeaVariation(sea_states=[(0.0, 1.0), (0.15, 1.5)], current_speed=[0.0, 0.05])
    cfg = SweepConfig(n=6, variation=VariationSpec(0.05, sea=sea), file=LIMITED)
    summary = run_sweep(cfg, tmp_path / "s", progress=False, with_sensitivity=False)
    rows = summary["sea_states"]
    assert [(r["sea_state"], r["hs"], r["n"]) for r in rows] == [(0, 0.0, 3), (1, 0.15, 3)]
    for name in ("C2", "C4"):
        calm, rough = (r["controllers"][name] for r in rows)
        # the rough sea is tracked worse in position, and the limits bite. Per axis it
        # need not be: the first-order force is zero-mean, and along x it can cancel part
        # of d_s (C4's x MIAC 2.72 -> 2.68 while y rises 1.75 -> 1.87 m)
        assert sum(rough["miac_mean"][:2]) > sum(calm["miac_mean"][:2])
        assert all(0 < f < 1 for f in rough["saturated_fraction_mean"][:2])
    results = load_results(tmp_path / "s", cfg)
    np.testing.assert_array_equal(results["sea_state"], [0, 1, 0, 1, 0, 1])
    np.testing.assert_array_equal(results["hs"], [0.0, 0.15] * 3)
    # the summary's means are the records' means
    sat = results["C4.saturated_fraction"][results["sea_state"] == 1]
    np.testing.assert_allclose(rows[1]["controllers"]["C4"]["saturated_fraction_mean"],
                               sat.mean(axis=0), rtol=1e-12)  # fmt: skip
    assert (tmp_path / "s" / "sea_states.png").stat().st_size > 0
    # a folder of another sea is refused: nothing stale is adopted
    calmer = VariationSpec(0.05, sea=SeaVariation(sea_states=[(0.0, 1.0)]))
    other = SweepConfig(n=6, variation=calmer, file=LIMITED)
    with pytest.raises(ValueError, match="sweep"):
        run_sweep(other, tmp_path / "s", progress=False, with_sensitivity=False)


def test_sweep_cli_sea_flags(tmp_path, capsys):
    path = tmp_path / "limited.toml"
    path.write_text(
        '[simulation]\ndt = 0.005\nt_final = 3.0\n[trajectory]\nkind = "SET1"\n'
        '[actuators]\nmax_tau = [2.0, 2.0, 0.5]\n[controllers]\nlist = ["C4"]\n'
    )
    args = ["sweep", "--scenario", str(path), "--n", "2", "--no-figures", "--no-sensitivity",
            "--json", "--sea-states", "0:1,0.1:1.5", "--current", "0.05",
            "--current-direction", "90", "--eta-std", "0.001"]  # fmt: skip
    assert main(args + ["--out", str(tmp_path / "o")]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["hs"] for r in out["sea_states"]] == [0.0, 0.1]
    assert out["config"]["variation"]["sea"]["current_direction_deg"] == 90.0
    # a bad flag: one line naming it, exit 2, nothing written
    for bad, word in ((["--sea-states", "0.1"], "--sea-states"),
                      (["--current", "1:0"], "--current"), (["--eta-std", "nan"], "--eta-std"),
                      (["--wave-direction", "30"], "--wave-direction")):  # fmt: skip
        flags = args[:7] + bad
        assert main(flags + ["--out", str(tmp_path / "bad")]) == 2
        err = capsys.readouterr().err
        assert word in err and err.count("\n") == 1
        assert not (tmp_path / "bad").exists()


def test_an_environment_table_in_a_sweep_points_to_the_flags():
    file = LIMITED | {"environment": {"current": {"speed": 0.1, "direction_deg": 0.0}}}
    with pytest.raises(ValueError, match=r"\[environment\].*--sea-states"):
        SweepConfig(n=2, file=file).validate()


@pytest.mark.slow  # end-to-end tuning at sea: ~35 s cold
def test_robust_tuning_over_sea_states_lowers_the_loss():
    sea = SeaVariation(sea_states=[(0.05, 1.2), (0.1, 1.5)], current_speed=[0.0, 0.05],
                       eta_std=0.001, noise_level=[0.0, 1.0])  # fmt: skip
    scenario = TuningSetup(trajectory="SET1", mode=usvjax.Continuous(), dt=0.01, t_final=4.0,
                        variation=VariationSpec(0.1, sea=sea)).validate()  # fmt: skip
    batch = draw_batch(scenario, 0, 4)
    assert batch.dist.waves is not None and batch.dist.noise is not None
    space = GainSpace.create("C2")
    loss_fn, _ = make_loss(space, scenario, batch)
    # the gradient through waves (frequencies shared by the batch), current and noise
    vg = _jitted_value_and_grad(loss_fn)  # the very program adam_tune runs below
    theta = space.initial() + 0.05 * jnp.cos(jnp.arange(space.size))
    grad = np.asarray(vg(theta)[1])
    for name in ("Kp[x]", "Kd[psi]"):
        i, h = space.labels().index(name), 1e-5
        e = jnp.zeros_like(theta).at[i].set(h)
        fd = (float(vg(theta + e)[0][0]) - float(vg(theta - e)[0][0])) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-4, err_msg=name)
    hist = adam_tune(loss_fn, space.initial(), AdamConfig(iters=4, lr=0.05), 4, progress=False)
    assert hist.best_loss[-1] < hist.loss[0] and hist.rejected == 0


@pytest.mark.slow  # two batched programs at sea: ~22 s cold
def test_shared_wave_frequencies_change_no_number():
    """The sweep's and the tuning loss's batches pass the frequencies once
    (usvjax.simulation.batching.shared_wave_frequencies): the same MIAC as every member's own copy,
    to rounding; a batch whose frequencies differ is passed as it is."""
    from usvjax.simulation.batching import batch_rollouts, shared_wave_frequencies

    s = _draw(VariationSpec(0.1, sea=SeaVariation(sea_states=[(0.05, 1.2), (0.1, 1.5)])),
              np.arange(4))  # fmt: skip
    rollout = usvjax.make_rollout("C4", "SET1", dt=5e-3, t_final=3.0)
    gains = resolve_gains("C4", None)
    dist, axes = shared_wave_frequencies(s.dist)
    assert dist.waves.omega.shape == (200,) and axes.waves.omega is None
    shared = batch_rollouts(rollout, in_axes=(None, 0, None, axes, 0, 0))
    own = batch_rollouts(rollout, in_axes=(None, 0, None, 0, 0, 0))
    a = shared(gains, s.plant, NOMINAL, dist, s.eta0, s.eta_dot0).miac
    b = own(gains, s.plant, NOMINAL, s.dist, s.eta0, s.eta_dot0).miac
    np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-12)
    other = s.dist._replace(waves=s.dist.waves._replace(omega=s.dist.waves.omega.at[1, 0].add(1.0)))
    passed, axes = shared_wave_frequencies(other)
    assert passed is other and axes == 0
