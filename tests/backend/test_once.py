"""The closed loop's evaluations traced once per rollout (usvjax.backend.once): each is
traced once; the rollout's metrics and history are bitwise those of the written-out
evaluations, and its gradient equal to the last few bits (the cotangent of a gain is
summed inside each call and then over the calls: another association of one sum)."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from usvjax.controllers import get_controller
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
