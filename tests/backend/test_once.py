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

# measurement noise changes the loop every period (ClosedLoop.at_period): the traced
# functions take it as an argument
_CASES = {
    "continuous": {"dt": 2e-3, "t_final": 0.2},
    "sampled": {"dt": 2e-3, "t_final": 0.2, "mode": "sampled", "ts": 0.01},
}


def _run(case, controller, written_out: bool, monkeypatch):
    if written_out:
        monkeypatch.setattr(closed_loop, "traced_once", lambda make, names: None)
    dist = usvjax.disturbance(noise=sensor_noise(0.002, 0.001, 3))
    rollout = make_rollout(controller, "SET2", history=True, fusion_boundaries=False,
                           **_CASES[case])  # fmt: skip
    args = (get_controller(controller).default_gains(), usvjax.cybership2(),
            usvjax.cybership2(), dist, *usvjax.initial_state("SET2"))  # fmt: skip

    def loss(gains):
        return jnp.sum(rollout(gains, *args[1:])[0].miac)

    # new functions, so that JAX's trace cache (an equal Rollout is the same function to
    # it) does not hand the written-out run the other one's program
    metrics, history = jax.jit(lambda *a: rollout(*a))(*args)
    grad = jax.jit(jax.grad(loss))(args[0])
    monkeypatch.undo()
    return metrics, history, grad


@pytest.mark.parametrize(("case", "controller"), [("continuous", "C2"), ("sampled", "C4")])
def test_numbers_those_of_the_written_out_evaluations(case, controller, monkeypatch):
    once = _run(case, controller, written_out=False, monkeypatch=monkeypatch)
    written = _run(case, controller, written_out=True, monkeypatch=monkeypatch)
    forward_once, tree = jax.tree_util.tree_flatten(once[:2])
    forward_written, tree_written = jax.tree_util.tree_flatten(written[:2])
    assert tree == tree_written
    for a, b in zip(forward_once, forward_written, strict=True):
        np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
    for a, b in zip(jax.tree_util.tree_leaves(once[2]), jax.tree_util.tree_leaves(written[2]),
                    strict=True):  # fmt: skip
        a, b = np.asarray(a), np.asarray(b)
        assert np.any(a != 0)  # a zero gradient would compare equal trivially
        # a reassociated sum: off by a few roundings of its largest terms
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.max(np.abs(b)))


@pytest.mark.parametrize(("case", "evaluations"), [
    ("continuous", {"rhs": 1}),
    # the law: at a sample with its state now (start, each sample) and at the end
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
    rollout = make_rollout("C2", "SET2", history=True, fusion_boundaries=False, **_CASES[case])
    args = (get_controller("C2").default_gains(), usvjax.cybership2(), usvjax.cybership2(),
            usvjax.disturbance(), *usvjax.initial_state("SET2"))  # fmt: skip
    jax.jit(lambda *a: rollout(*a)).trace(*args)  # a new function: traced here
    assert calls == evaluations
