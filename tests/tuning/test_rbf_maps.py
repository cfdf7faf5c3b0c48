"""C4's network as parameters: input maps (25)-(26), tunable centres and width."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tuning.loss import TuningSetup, draw_batch, make_loss
from tuning.space import GainSpace
from usvjax.config.gains import load_gain_overrides, resolve_gains
from usvjax.controllers.rbf import (
    INPUT_MAPS,
    OPERATING_RANGES,
    default_centres,
    input_scale_of,
    rbf_features,
)
from usvjax.experiments.variation import VariationSpec

RNG = np.random.default_rng(21)
P = RNG.normal(size=12) * np.array([2, 2, 0.2, 1e-2, 1e-2, 1e-2, 40, 40, 3, 1e-3, 1e-3, 1e-3])
RANGES = np.array([r for block in OPERATING_RANGES for r in block])


def test_paper_map_is_eq26_bitwise():
    g = usvjax.smc_gains()
    np.testing.assert_array_equal(g.input_scale, np.ones(12))
    with_scale = np.asarray(rbf_features(P, g.centres, g.width, g.input_scale))
    without = np.asarray(rbf_features(P, g.centres, g.width))
    np.testing.assert_array_equal(with_scale, without)
    expected = np.exp(-np.sum((P - np.asarray(g.centres)) ** 2, axis=1) / 100.0)
    np.testing.assert_allclose(without, expected, rtol=1e-6)


def test_errors_map_sees_only_e_and_e_dot():
    g = usvjax.smc_gains(input_map="errors", width=0.5)
    err = np.r_[3:6, 9:12]
    h = np.asarray(rbf_features(P, g.centres, g.width, g.input_scale))
    # a different reference (eta_d_dot, eta_d) leaves h exactly as it was
    moved = P.copy()
    moved[np.r_[0:3, 6:9]] += np.array([1.0, -2.0, 0.3, 50.0, -7.0, 2.0])
    np.testing.assert_array_equal(h, np.asarray(rbf_features(moved, g.centres, g.width,
                                                             g.input_scale)))  # fmt: skip
    c = np.asarray(g.centres)[:, err]
    np.testing.assert_allclose(h, np.exp(-np.sum((P[err] - c) ** 2, axis=1) / 0.25), rtol=1e-6)
    # the errors' own centres are the paper's
    np.testing.assert_array_equal(c, np.asarray(default_centres())[:, err])


def test_scaled_map_divides_by_the_operating_range():
    g = usvjax.smc_gains(input_map="scaled", width=2.0)
    np.testing.assert_allclose(np.asarray(g.input_scale), 1.0 / RANGES, rtol=1e-6)
    c = np.asarray(g.centres)  # in the mapped space: the paper's offsets
    np.testing.assert_array_equal(c, default_centres())
    h = np.asarray(rbf_features(P, g.centres, g.width, g.input_scale))
    q = P / RANGES - c
    np.testing.assert_allclose(h, np.exp(-np.sum(q**2, axis=1) / 4.0), rtol=1e-5)
    # with eta_d at tens of metres the paper's Gaussians vanish; the scaled ones do not
    paper = usvjax.smc_gains()
    assert np.max(rbf_features(P, paper.centres, paper.width, paper.input_scale)) < 1e-3
    assert np.max(h) > 1e-3


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(input_map="nets"), "input map 'nets'"),
        (dict(input_scale=np.zeros(12)), "at least one input"),
        (dict(input_scale=-np.ones(12)), "input_scale"),
        (dict(input_scale=np.ones(6)), r"shape \(12,\)"),
        (dict(n_nodes=0), "n_nodes"),
    ],
)
def test_bad_network_settings(kwargs, match):
    with pytest.raises(ValueError, match=match):
        usvjax.smc_gains(**kwargs)


def test_gain_file_names_the_map_and_round_trips():
    for name in INPUT_MAPS:
        gains = resolve_gains("C4", load_gain_overrides({"C4": {"input_map": name}})["C4"])
        np.testing.assert_array_equal(gains.input_scale, input_scale_of(name))
    space = GainSpace.create("C4", tuned=("Kv", "centres", "width"),
                             base=usvjax.smc_gains(input_map="scaled", n_nodes=3))  # fmt: skip
    theta = space.initial() + 0.1
    text = json.dumps({"C4": space.to_json(theta)})
    again = resolve_gains("C4", load_gain_overrides(text)["C4"])
    tuned = space.to_gains(theta)
    for field in tuned._fields:
        np.testing.assert_allclose(getattr(again, field), getattr(tuned, field), rtol=1e-6)
    with pytest.raises(ValueError, match="C4.Kv must be a number"):
        load_gain_overrides({"C4": {"Kv": "large"}})


def test_centres_are_tuned_as_themselves_and_width_positive():
    space = GainSpace.create("C4", tuned=("centres", "width"))
    assert space.size == 5 * 12 + 1
    assert space.labels()[0] == "centres[0, 0]" and space.labels()[-1] == "width"
    theta = space.initial()
    np.testing.assert_array_equal(theta[:60], np.ravel(space.base.centres))
    g = space.to_gains(theta.at[-1].set(-50.0).at[0].set(-3.0))
    assert float(g.width) > 0 and float(g.centres[0, 0]) == -3.0
    with pytest.raises(ValueError, match="signed gains"):
        GainSpace.create("C4", tuned=("centres",), bounds={"centres": (0.1, 1.0)})


SMALL = TuningSetup(
    trajectory="SET1", mode=usvjax.Continuous(), dt=2e-3, t_final=0.6,
    variation=VariationSpec(0.2),
)  # fmt: skip


@pytest.mark.slow  # reverse mode through C4's network: ~85 s cold
def test_loss_gradient_through_the_network_matches_differences():
    """Gradients with respect to centres, width and delta (scaled map, where h is O(1))."""
    base = usvjax.smc_gains(input_map="scaled", width=3.0, n_nodes=2)
    space = GainSpace.create("C4", tuned=("delta", "centres", "width"), base=base)
    loss_fn, _ = make_loss(space, SMALL, draw_batch(SMALL, 0, 2), checkpoint=False)
    vg = jax.jit(jax.value_and_grad(lambda th: loss_fn(th)[0]))
    theta = space.initial() + 0.1 * jnp.cos(jnp.arange(space.size))  # a generic point
    _, grad = vg(theta)
    labels = space.labels()
    for name in ("delta", "width", "centres[0, 9]", "centres[1, 4]"):
        i = labels.index(name)
        h = 1e-5
        step = jnp.zeros_like(theta).at[i].set(h)
        fd = (float(vg(theta + step)[0]) - float(vg(theta - step)[0])) / (2 * h)
        assert abs(float(grad[i])) > 0, name
        np.testing.assert_allclose(float(grad[i]), fd, rtol=2e-3, err_msg=name)
    # centres of a component the map drops get no gradient ("errors" drops eta_d)
    errors = GainSpace.create("C4", tuned=("centres",),
                              base=usvjax.smc_gains(input_map="errors", n_nodes=2))  # fmt: skip
    loss_e, _ = make_loss(errors, SMALL, draw_batch(SMALL, 0, 2), checkpoint=False)
    g = np.asarray(jax.grad(lambda th: loss_e(th)[0])(errors.initial())).reshape(2, 12)
    assert np.all(g[:, np.r_[0:3, 6:9]] == 0) and np.any(g[:, 9:12] != 0)
