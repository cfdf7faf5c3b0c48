"""A loop's carry with tangents from its first trip (usvjax.backend.tangents): the
identity without differentiation, the same derivatives in both modes, reverse mode's
fixed point reached in one pass, and no non-finite cotangent leaks into the anchors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from jax._src.lax.control_flow import loops  # the linearisations counted below only

import usvjax
from usvjax.backend.tangents import with_tangents
from usvjax.simulation import integrator, scan


def _loop(g, tangents):
    """A scan whose carry starts at constants: (a, b) -> (a + g b, 1.1 b + g a)."""
    c0 = (jnp.zeros(()), jnp.ones(()))
    if tangents:
        c0 = with_tangents(c0, g)

    def body(c, _):
        a, b = c
        return (a + g * b, 1.1 * b + g * a), None

    return jax.lax.scan(body, c0, None, length=5)[0]


@pytest.mark.parametrize("g", [0.3, -2.0])
def test_values_and_derivatives_are_those_without_it(g):
    plain, given = _loop(g, False), _loop(g, True)
    assert all(np.asarray(p) == np.asarray(q) for p, q in zip(plain, given, strict=True))
    for mode in (jax.jacfwd, jax.jacrev):
        d_plain, d_given = mode(_loop)(g, False), mode(_loop)(g, True)
        for p, q in zip(d_plain, d_given, strict=True):
            np.testing.assert_array_equal(np.asarray(q), np.asarray(p))
    assert float(jax.grad(lambda x: _loop(x, True)[0])(g)) != 0.0  # a derivative, not 0


def test_reverse_mode_linearises_the_body_once(monkeypatch):
    original = getattr(loops.ad, "linearize_jaxpr", None)
    if original is None:
        pytest.skip("this JAX's scan is differentiated without linearize_jaxpr")
    calls = []

    def counted(jaxpr, nonzeros, *args, **kwargs):
        calls.append(tuple(nonzeros))
        return original(jaxpr, nonzeros, *args, **kwargs)

    monkeypatch.setattr(loops.ad, "linearize_jaxpr", counted)
    jax.make_jaxpr(jax.grad(lambda x: _loop(x, False)[0]))(0.3)
    without = len(calls)
    calls.clear()
    jax.make_jaxpr(jax.grad(lambda x: _loop(x, True)[0]))(0.3)
    # the fixed point: the carry's tangents found trip by trip, or all there at once
    assert (without, len(calls)) == (2, 1)


def test_no_cotangent_of_the_start_reaches_the_anchors():
    # d sqrt(x)/dx is inf at x = 0: the start's cotangent is inf, and the anchor's
    # derivative stays exactly 1 (a select, not 0 * inf)
    def f(g):
        return jnp.sqrt(with_tangents(jnp.zeros(()), g)) + g

    assert float(jax.grad(f)(2.0)) == 1.0


def test_anchors_without_inexact_leaves_leave_the_tree_as_it_is():
    tree = {"k": jnp.arange(3)}
    assert with_tangents(tree, {"seed": jnp.int32(4)}) is tree


@pytest.mark.slow  # two gradient programs of a rollout (the toy loop above: the device)
@pytest.mark.parametrize("trajectory", ["SET1", "SET2"])
def test_a_rollouts_gradient_is_bitwise_the_same(trajectory, monkeypatch):
    def grad(identity):
        if identity:
            for module in (scan, integrator):
                monkeypatch.setattr(module, "with_tangents", lambda tree, anchors: tree)
        rollout = usvjax.make_rollout("C2", trajectory, dt=2e-3, t_final=0.1,
                                      fusion_boundaries=False)  # fmt: skip
        v = usvjax.cybership2()
        rest = (v, v, usvjax.disturbance(), *usvjax.initial_state(trajectory))
        return jax.jit(jax.grad(lambda g: rollout(g, *rest).miac.sum()))(usvjax.pid_gains())

    given, plain = grad(False), grad(True)
    for p, q in zip(jax.tree_util.tree_leaves(plain), jax.tree_util.tree_leaves(given),
                    strict=True):  # fmt: skip
        np.testing.assert_array_equal(np.asarray(q), np.asarray(p))
