"""Gain tuning: gradients against finite differences, the optimiser's guard and resume."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tests.compiles import compiles
from tuning.loss import TuningSetup, batch_metrics, draw_batch, evaluate, make_loss
from tuning.optimise import AdamConfig, adam_tune
from tuning.space import GainSpace
from usvjax.controllers import get_controller
from usvjax.experiments.variation import VariationSpec
from usvjax.simulation.modes import Sampled

SMALL = TuningSetup(
    trajectory="SET1", mode=Sampled(0.01), dt=2e-3, t_final=1.5, variation=VariationSpec(0.2)
)


@pytest.fixture(scope="module")
def small_loss():
    space = GainSpace.create("C4")
    batch = draw_batch(SMALL, 0, 3)
    loss_fn, info = make_loss(space, SMALL, batch)
    return space, batch, loss_fn, info


def _value_and_grad(loss_fn):
    """The compiled ``value_and_grad`` adam_tune uses on this loss: one program for every
    test of this module (the loss value, its parts and its gradient)."""
    from tuning.optimise import _jitted_value_and_grad

    return _jitted_value_and_grad(loss_fn)


def test_gradient_matches_central_differences(small_loss):
    space, _, loss_fn, _ = small_loss
    theta = space.initial() + 0.05 * jnp.sin(jnp.arange(space.size))  # a generic point
    vg = _value_and_grad(loss_fn)

    def f(th):
        return vg(th)[0][0]

    grad = np.asarray(vg(theta)[1])
    labels = space.labels()
    checked = 0
    for name in ("K[x]", "Kv[y]", "xi[psi]", "H[x]", "delta"):
        i = labels.index(name)
        h = 1e-5
        e = jnp.zeros_like(theta).at[i].set(h)
        fd = (float(f(theta + e)) - float(f(theta - e))) / (2 * h)
        np.testing.assert_allclose(grad[i], fd, rtol=1e-4, err_msg=name)
        checked += 1
    assert checked >= 3


def test_smoothed_miac_within_one_percent(small_loss):
    space, _, loss_fn, _ = small_loss
    (_, parts), _ = _value_and_grad(loss_fn)(space.initial())
    ratio = np.asarray(parts.smooth_miac) / np.asarray(parts.miac)
    assert np.all((ratio > 0.99) & (ratio <= 1.0))


def test_initial_loss_is_normalised(small_loss):
    space, _, loss_fn, info = small_loss
    (loss, _), _ = _value_and_grad(loss_fn)(space.initial())
    # three tracking terms at ~1 (smoothing takes <= 1 %) plus the effort term at 1
    assert 3.95 < float(loss) <= 4.0 + 1e-12
    assert all(e > 0 for e in info["eps"])


def test_another_seed_start_smoothing_and_weights_compile_nothing(small_loss):
    """A tuning run's numbers are values of its programs: another batch of the same size,
    other starting gains, smoothing and weights reuse the gradient program, and it gives
    that setup's own loss (a stale constant would give the first one's)."""
    space, _, loss_fn, _ = small_loss
    jax.block_until_ready(_value_and_grad(loss_fn)(space.initial()))
    space2 = GainSpace.create("C4", base=get_controller("C4").default_gains(Kv=80.0, xi=90.0))
    batch2 = draw_batch(SMALL, 5, 3)
    out = {}

    def second():
        loss2, _ = make_loss(space2, SMALL, batch2, weights=(2.0, 1.0, 1.0), effort_weight=0.5,
                             smoothing=0.01)  # fmt: skip
        out["value"] = _value_and_grad(loss2)(space2.initial())
        return out["value"]

    assert compiles(second) == 0
    (loss, parts), _ = out["value"]
    exact = batch_metrics(space2, SMALL, batch2, space2.initial())
    np.testing.assert_allclose(parts.miac, exact.miac, rtol=1e-12)
    # 2 + 1 + 1 tracking terms at ~1 (smoothing takes <= 1 %) plus 0.5 x the effort at 1
    assert 4.45 < float(loss) <= 4.5 + 1e-12


def test_few_adam_iterations_lower_the_training_loss(small_loss):
    space, _, loss_fn, _ = small_loss
    hist = adam_tune(loss_fn, space.initial(), AdamConfig(iters=4, lr=0.05), 3, progress=False)
    assert hist.best_loss[-1] < hist.loss[0]
    assert hist.rejected == 0


def test_resumed_run_equals_uninterrupted(small_loss, tmp_path):
    space, _, loss_fn, _ = small_loss
    cfg = AdamConfig(iters=4, lr=0.05, checkpoint_every=1)
    straight = adam_tune(loss_fn, space.initial(), cfg, 3, progress=False)
    state = tmp_path / "state.pkl"
    adam_tune(loss_fn, space.initial(), cfg, 3, state_path=state, progress=False, stop_after=2)
    resumed = adam_tune(loss_fn, space.initial(), cfg, 3, state_path=state, progress=False)
    assert resumed.loss == straight.loss
    assert resumed.final_theta == straight.final_theta


def test_non_finite_steps_are_rejected():
    def loss_fn(theta):
        value = jnp.sum((theta - 1.0) ** 2)
        # NaN once theta[0] passes 0.3: the guard must refuse to step into it
        value = jnp.where(theta[0] > 0.3, jnp.nan, value)
        return value, None

    hist = adam_tune(loss_fn, jnp.zeros(2), AdamConfig(iters=30, lr=0.1), 1, progress=False)
    assert hist.rejected > 0
    assert np.all(np.isfinite(hist.best_loss))
    assert np.isfinite(hist.final_theta).all()


@pytest.mark.parametrize(
    "kwargs,match",
    [
        (dict(bounds={"Kv": (0.0, 10.0)}), "0 < lo < hi"),
        (dict(bounds={"Kv": (-1.0, 500.0)}), "lo"),
        (dict(bounds={"Kv": (200.0, 500.0)}), "outside"),
        (dict(tuned=("Kvv",)), "unknown gain"),
        (dict(tuned=()), "nothing to tune"),
    ],
)
def test_bad_gain_space(kwargs, match):
    with pytest.raises(ValueError, match=match):
        GainSpace.create("C4", **kwargs)


@pytest.mark.parametrize("iters", [0, -3])
def test_bad_iters(iters):
    with pytest.raises(ValueError, match="iters"):
        AdamConfig(iters=iters).validate()


def test_bounded_gains_stay_inside():
    space = GainSpace.create("C4", tuned=("Kv",), bounds={"Kv": (50.0, 200.0)})
    for shift in (-50.0, 0.0, 50.0):
        kv = np.asarray(space.to_gains(space.initial() + shift).Kv)
        assert np.all((kv >= 50.0 * (1 - 1e-12)) & (kv <= 200.0 * (1 + 1e-12)))
    np.testing.assert_allclose(space.to_gains(space.initial()).Kv, 100.0, rtol=1e-12)


@pytest.mark.slow
def test_tune_cli_writes_gains_that_reproduce_loads(tmp_path):
    from usvjax.cli import main

    out = tmp_path / "tune"
    rc = main(
        [
            "tune",
            "--controller",
            "C2",
            "--iters",
            "2",
            "--batch",
            "2",
            "--heldout",
            "2",
            "--t-final",
            "1.0",
            "--out",
            str(out),
            "--no-figures",
            "--json",
        ]
    )
    assert rc == 0
    gains = json.loads((out / "gains.json").read_text())
    assert set(gains) == {"C2"} and set(gains["C2"]) == {"Kp", "Kd", "Ki"}
    summary = json.loads((out / "summary.json").read_text())
    r = summary["results"]["adam"]
    assert r["iterations"] == 2 and len(r["heldout_after"]["miac"]) == 3
    rc = main(
        [
            "reproduce",
            "--out",
            str(tmp_path / "rep"),
            "--t-final",
            "0.2",
            "--dt",
            "2e-3",
            "--no-figures",
            "--gains",
            str(out / "gains.json"),
            "--controllers",  # the gains file holds C2's
            "C2",
        ]
    )
    assert rc == 0


def test_evaluate_exact_metrics(small_loss):
    space, batch, _, _ = small_loss
    ev = evaluate(space, SMALL, batch, space.initial())
    assert ev["n"] == 3 and ev["n_diverged"] == 0 and len(ev["effort"]) == 3


def test_gradient_free_baselines_improve_a_quadratic():
    from tuning.optimise import cmaes_tune, random_search

    def loss_fn(theta):
        return jnp.sum((theta - 0.5) ** 2), None

    theta0 = jnp.zeros(3)
    for run in (cmaes_tune, random_search):
        hist = run(loss_fn, theta0, 1e9, 1, max_iters=15, progress=False)
        assert hist.best_loss[-1] < 0.5 * float(loss_fn(theta0)[0])
        assert hist.rollouts == sorted(hist.rollouts) and hist.rollouts[0] > 0
        assert len(hist.loss) == 15


_SHARDED_LOSS = """
import json, jax
jax.config.update("jax_enable_x64", True)
from tuning.loss import TuningSetup, draw_batch, make_loss
from tuning.space import GainSpace
from usvjax.experiments.variation import VariationSpec
from usvjax.simulation.modes import Sampled
scenario = TuningSetup(trajectory="SET1", mode=Sampled(0.01), dt=2e-3, t_final=0.2,
                    variation=VariationSpec(0.2))
space = GainSpace.create("C2")
loss_fn, _ = make_loss(space, scenario, draw_batch(scenario, 0, 4))
(value, _), grad = jax.jit(jax.value_and_grad(loss_fn, has_aux=True))(space.initial())
print(json.dumps({"devices": jax.local_device_count(), "value": float(value),
                  "grad": [float(g) for g in grad]}))
"""


@pytest.mark.slow
def test_tuning_loss_sharded_over_devices_equals_one_device():
    """The batch split over 2 devices (as usvjax tune does on 2 cores) changes nothing."""
    import os
    import subprocess
    import sys

    runs = []
    for n in (1, 2):
        env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={n}")
        proc = subprocess.run(
            [sys.executable, "-c", _SHARDED_LOSS], capture_output=True, text=True, env=env
        )
        assert proc.returncode == 0, proc.stderr
        runs.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    assert [r["devices"] for r in runs] == [1, 2]
    np.testing.assert_allclose(runs[1]["value"], runs[0]["value"], rtol=1e-12)
    np.testing.assert_allclose(runs[1]["grad"], runs[0]["grad"], rtol=1e-10, atol=1e-14)
