"""Sensor noise: zero noise changes nothing, the realisation is reproducible from its
seed and independent across seeds, its statistics are the asked ones, it batches, the
controller (not the plant) sees it, and scenario files carry it."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.cli import main
from usvjax.elements.sensors import noise_sample, sensor_noise

# jitted: called eagerly, each call traced, lowered and loaded its scan again (0.6-0.7 s)
ROLLOUT = jax.jit(usvjax.make_rollout("C2", "SET1", dt=2e-3, t_final=4.0))
GAINS, PLANT = usvjax.pid_gains(), usvjax.cybership2()
ETA0, ETA_DOT0 = usvjax.initial_state("SET1")


def _metrics(noise=None):
    return ROLLOUT(GAINS, PLANT, PLANT, usvjax.disturbance(noise=noise), ETA0, ETA_DOT0)


def test_zero_noise_gives_the_numbers_without_noise():
    # Two programs (with and without the noise element): XLA:CPU may contract their
    # arithmetic into FMAs differently, so they agree to rounding, not bitwise.
    plain, zero = _metrics(), _metrics(sensor_noise(0.0, 0.0, seed=5))
    for a, b in zip(plain, zero, strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-14, atol=0)
    # the control: a noise of 1e-9 (m, m/s) already shows, far above that rounding
    tiny = _metrics(sensor_noise(1e-9, 1e-9, seed=5))
    plain_tau = np.asarray(plain.mean_abs_tau)
    assert np.all(np.abs(np.asarray(tiny.mean_abs_tau) - plain_tau) > 1e-12 * plain_tau)


def test_reproducible_from_the_seed_and_different_across_seeds():
    a, b = _metrics(sensor_noise(0.01, 0.01, 3)), _metrics(sensor_noise(0.01, 0.01, 3))
    c = _metrics(sensor_noise(0.01, 0.01, 4))
    np.testing.assert_array_equal(np.asarray(a.miac), np.asarray(b.miac))
    assert not np.array_equal(np.asarray(a.miac), np.asarray(c.miac))
    assert np.all(np.asarray(a.mean_abs_tau) != np.asarray(_metrics().mean_abs_tau))


def test_samples_have_the_asked_standard_deviations_and_no_mean():
    noise = sensor_noise([0.01, 0.02, 0.003], [0.1, 0.2, 0.05], seed=1)
    eta, eta_dot = jax.vmap(lambda k: noise_sample(noise, k))(jnp.arange(20000))
    for got, want in ((eta, [0.01, 0.02, 0.003]), (eta_dot, [0.1, 0.2, 0.05])):
        arr = np.stack([np.asarray(c) for c in got], axis=1)
        np.testing.assert_allclose(arr.std(axis=0), want, rtol=0.03)
        assert np.all(np.abs(arr.mean(axis=0)) < 0.03 * np.asarray(want))


def test_draws_are_uncorrelated_across_periods_components_and_keys():
    a = sensor_noise(1.0, 1.0, seed=1)
    b = sensor_noise(1.0, 1.0, seed=2)

    def draws(noise):
        eta, eta_dot = jax.vmap(lambda k: noise_sample(noise, k))(jnp.arange(20000))
        return np.stack([np.asarray(c) for c in (*eta, *eta_dot)], axis=1)  # (20000, 6)

    za, zb = draws(a), draws(b)
    bound = 4 / np.sqrt(len(za))  # four standard errors of a correlation of 20000 pairs
    corr = np.corrcoef(np.hstack([za, zb]).T)
    off_diagonal = corr[~np.eye(12, dtype=bool)]
    assert np.max(np.abs(off_diagonal)) < bound  # components and keys
    lag1 = [np.corrcoef(za[:-1, j], za[1:, j])[0, 1] for j in range(6)]
    assert np.max(np.abs(lag1)) < bound  # consecutive periods
    # the tails of a normal, not of a uniform: 0.27 % beyond 3 sigma
    assert 0.0015 < np.mean(np.abs(za) > 3) < 0.004


def test_batched_keys_equal_single_runs():
    noises = jax.vmap(lambda s: sensor_noise(0.01, 0.01, 0)._replace(
        key=jax.random.PRNGKey(s)))(jnp.arange(2))  # fmt: skip
    batched = jax.vmap(lambda n: _metrics(n).miac)(noises)
    for s in range(2):
        np.testing.assert_allclose(
            np.asarray(batched[s]), np.asarray(_metrics(sensor_noise(0.01, 0.01, s)).miac),
            rtol=1e-12,
        )  # fmt: skip


def test_bad_noise_is_refused():
    with pytest.raises(ValueError, match="eta_std must be >= 0"):
        sensor_noise(-0.1)
    with pytest.raises(ValueError, match="seed"):
        sensor_noise(0.1, seed=-1)


def test_sensors_in_a_scenario_file(tmp_path, capsys):
    base = "[simulation]\ndt = 0.002\nt_final = 4.0\n[controllers]\nlist = ['C2']\n"
    path = tmp_path / "s.toml"
    path.write_text(base + "[sensors]\neta_std = [0.01, 0.01, 0.002]\neta_dot_std = 0.02\n")
    assert main(["run", str(path), "--out", str(tmp_path / "a"), "--json"]) == 0
    noisy = json.loads(capsys.readouterr().out)["C2"]["miac"]
    record = json.loads((tmp_path / "a" / "scenario.json").read_text())["scenario"]
    assert record["sensors"]["eta_dot_std"] == 0.02
    path.write_text(base)
    assert main(["run", str(path), "--out", str(tmp_path / "b"), "--json"]) == 0
    clean = json.loads(capsys.readouterr().out)["C2"]["miac"]
    assert all(n != c for n, c in zip(noisy, clean, strict=True))
    path.write_text(base + "[sensors]\neta_std = -0.01\n")
    assert main(["run", str(path), "--out", str(tmp_path / "c")]) == 2
    assert "[sensors] eta_std must be >= 0" in capsys.readouterr().err
    assert not (tmp_path / "c").exists()
