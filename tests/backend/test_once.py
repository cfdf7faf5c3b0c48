"""The closed loop's evaluations traced once per rollout (usvjax.backend.once): each is
traced once; the rollout's metrics and history are bitwise those of the written-out
evaluations, and its gradient equal to the last few bits (the cotangent of a gain is
summed inside each call and then over the calls: another association of one sum). The
functions kept one call (``one_call``: the RBF features, d_s) leave the bits as they
are and stay one call in the jaxpr."""

import jax
import jax.extend
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.controllers import get_controller, rbf
from usvjax.elements import disturbances
from usvjax.elements.sensors import sensor_noise
from usvjax.simulation import closed_loop
from usvjax.simulation.closed_loop import ClosedLoop
from usvjax.simulation.rollout import make_rollout

_CASES = {
    "continuous": {"dt": 2e-3, "t_final": 0.1},
    "sampled": {"dt": 2e-3, "t_final": 0.1, "mode": "sampled", "ts": 0.01},
}


def _rollout(case, controller, history, written_out, monkeypatch):
    """The rollout and its arguments; with ``written_out`` the loop's evaluations are
    the methods themselves. Measurement noise changes the loop every period
    (``ClosedLoop.at_period``): the traced functions take it as an argument."""
    if written_out:
        monkeypatch.setattr(closed_loop, "traced_once", lambda make, names: None)
    dist = usvjax.disturbance(noise=sensor_noise(0.002, 0.001, 3))
    rollout = make_rollout(controller, "SET2", history=history, fusion_boundaries=False,
                           **_CASES[case])  # fmt: skip
    args = (get_controller(controller).default_gains(), usvjax.cybership2(),
            usvjax.cybership2(), dist, *usvjax.initial_state("SET2"))  # fmt: skip
    return rollout, args


def _both(case, controller, history, monkeypatch, run):
    """``run(rollout, args)`` with the evaluations traced once and written out."""
    out = []
    for written_out in (False, True):
        out.append(run(*_rollout(case, controller, history, written_out, monkeypatch)))
        monkeypatch.undo()
    return out


# new functions each time (lambda, closure), so that JAX's trace cache (an equal Rollout
# is the same function to it) does not hand the written-out run the other one's program
@pytest.mark.parametrize("case", sorted(_CASES))
def test_metrics_and_history_bitwise_those_of_the_written_out_evaluations(case, monkeypatch):
    once, written = _both(case, "C2", True, monkeypatch,
                          lambda r, args: jax.jit(lambda *a: r(*a))(*args))  # fmt: skip
    leaves, tree = jax.tree_util.tree_flatten(once)
    leaves_written, tree_written = jax.tree_util.tree_flatten(written)
    assert tree == tree_written
    for a, b in zip(leaves, leaves_written, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    assert np.all(np.asarray(once[0].miac) > 0)  # it ran


@pytest.mark.slow  # four gradient programs
@pytest.mark.parametrize("case", sorted(_CASES))
def test_gradient_that_of_the_written_out_evaluations(case, monkeypatch):
    def grad(r, args):
        return jax.jit(jax.grad(lambda g: jnp.sum(r(g, *args[1:]).miac)))(args[0])

    once, written = _both(case, "C2", False, monkeypatch, grad)
    for a, b in zip(jax.tree_util.tree_leaves(once), jax.tree_util.tree_leaves(written),
                    strict=True):  # fmt: skip
        a, b = np.asarray(a), np.asarray(b)
        assert np.any(a != 0)  # a zero gradient would compare equal trivially
        # a reassociated sum: off by a few roundings of its largest terms
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.max(np.abs(b)))


@pytest.mark.parametrize(("case", "evaluations"), [
    ("continuous", {"rhs": 1}),
    ("sampled", {"sample": 1, "sample_record": 1, "plant_rhs": 1}),
])  # fmt: skip
def test_each_evaluation_traced_once(case, evaluations, monkeypatch):
    calls = dict.fromkeys(evaluations, 0)
    for name in evaluations:
        method = getattr(ClosedLoop, name)

        def counted(self, *a, _name=name, _method=method):
            calls[_name] += 1
            return _method(self, *a)

        monkeypatch.setattr(ClosedLoop, name, counted)
    rollout, args = _rollout(case, "C2", True, False, monkeypatch)
    jax.jit(lambda *a: rollout(*a)).trace(*args)  # a new function: traced here
    assert calls == evaluations


def _calls_named(jaxpr, name):
    """The calls of ``name`` in ``jaxpr`` and the jaxprs inside it, each counted once."""
    count = 0
    for eqn in jaxpr.eqns:
        if eqn.params.get("name") == name:
            count += 1
        for sub in jax.extend.core.jaxprs_in_params(eqn.params):
            count += _calls_named(sub, name)
    return count


def test_one_call_functions_stay_calls_in_a_rollout(monkeypatch):
    rollout, args = _rollout("sampled", "C4", True, False, monkeypatch)
    jaxpr = jax.make_jaxpr(lambda *a: rollout(*a))(*args).jaxpr
    assert _calls_named(jaxpr, "_features") >= 1
    assert _calls_named(jaxpr, "environmental_force_from_phase_trig") >= 1


def _one_call_work(features, force):
    """Values and derivatives through both functions, batched: what a rollout asks."""

    def work(p, centres, width, t):
        h = features(tuple(p), centres, width, 1.0 / jnp.arange(1.0, 13.0))
        phase = jnp.outer(jnp.arange(1.0, 4.0), jnp.array([0.3, -0.2]))
        d = force(t, 1.5, jnp.cos(phase), jnp.sin(phase))
        return jnp.sum(jnp.stack(h)) * (d.x + d.y + d.z)

    both = jax.value_and_grad(work, argnums=(0, 1, 2, 3))
    return jax.jit(jax.vmap(both, in_axes=(1, None, None, 0)))


def test_one_call_functions_keep_the_bits():
    key = jax.random.key(3)
    p = jax.random.normal(key, (12, 7))
    centres = rbf.default_centres(5, "paper")
    t = jnp.linspace(0.0, 30.0, 7)
    once = _one_call_work(rbf.rbf_features, disturbances.environmental_force_from_phase_trig)
    once = once(p, centres, 2.0, t)

    def features_written_out(p, centres, width, scale):
        return rbf._features.__wrapped__(p, jnp.asarray(centres), width, scale)

    force_written_out = disturbances.environmental_force_from_phase_trig.__wrapped__
    written = _one_call_work(features_written_out, force_written_out)(p, centres, 2.0, t)
    for a, b in zip(jax.tree_util.tree_leaves(once), jax.tree_util.tree_leaves(written),
                    strict=True):  # fmt: skip
        assert np.any(np.asarray(a) != 0)
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
