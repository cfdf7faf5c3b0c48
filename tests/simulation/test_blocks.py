"""A history run in blocks (usvjax.simulation.blocks): every horizon one program, the
blocks handing their carry on exactly."""

import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
import pytest

import usvjax
from tests.compiles import compiles
from usvjax.simulation.blocks import _unravel, carry_like, run_in_blocks
from usvjax.simulation.rollout import make_rollout

pytestmark = pytest.mark.usefixtures("no_stored_results")  # conftest.py: counts below

_DT = 1e-2  # C2 on SET1, 0.01 s periods: a cheap program


@pytest.fixture(scope="module")
def blocks():
    """``run(n_periods, size)``: C2 SET1 in blocks of ``size`` periods (64 or 256)."""
    fns = {}
    for size in (64, 256):
        roll = make_rollout("C2", "SET1", dt=_DT, t_final=size * _DT, history=True, single=True)
        fns[size] = (jax.jit(roll.block), roll.initial_carry)
    v, (e0, ed0) = usvjax.cybership2(), usvjax.initial_state("SET1")
    args = (usvjax.pid_gains(), v, v, usvjax.disturbance(), e0, ed0, None)

    def run(n, size):
        block, start = fns[size]
        return run_in_blocks(block, args, carry_like(start, start, *args), n, size)

    return run


@pytest.mark.parametrize("n", [1, 63, 64, 200])
def test_more_blocks_give_the_numbers_of_fewer(blocks, n):
    many, one = blocks(n, 64), blocks(n, 256)
    assert many[1].t.shape == (n + 1,) and many[1].eta.shape == (n + 1, 3)
    for (path, a), b in zip(jax.tree_util.tree_flatten_with_path(many)[0],
                            jax.tree_util.tree_leaves(one), strict=True):  # fmt: skip
        np.testing.assert_array_equal(a, b, err_msg=jax.tree_util.keystr(path))


def test_a_longer_horizon_compiles_nothing_and_continues_the_shorter(blocks):
    short = blocks(150, 64)
    assert compiles(lambda: blocks(300, 64)) == 0
    long = blocks(300, 64)
    np.testing.assert_allclose(long[1].t, np.arange(301) * _DT, rtol=1e-15)
    # the horizon only cuts the run: the shorter run's first 150 rows are the longer's,
    # and its last (the record at the end, evaluated apart from the periods') is to rounding
    for a, b in zip(jax.tree_util.tree_leaves(short[1]), jax.tree_util.tree_leaves(long[1]),
                    strict=True):  # fmt: skip
        np.testing.assert_array_equal(a[:150], b[:150])
        np.testing.assert_allclose(a[150], b[150], rtol=1e-14, atol=1e-15)
    assert not np.array_equal(short[0].miac, long[0].miac)


def test_blocks_equal_one_scan_to_rounding(blocks):
    n = 200
    roll = make_rollout("C2", "SET1", dt=_DT, t_final=n * _DT, history=True, single=True)
    v, (e0, ed0) = usvjax.cybership2(), usvjax.initial_state("SET1")
    scanned = jax.jit(roll)(usvjax.pid_gains(), v, v, usvjax.disturbance(), e0, ed0)
    for (path, a), b in zip(jax.tree_util.tree_flatten_with_path(blocks(n, 64))[0],
                            jax.tree_util.tree_leaves(scanned), strict=True):  # fmt: skip
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-14, err_msg=jax.tree_util.keystr(path))


def test_the_rows_unravel_as_ravel_pytree_ravels():
    from usvjax.vec3 import Vec3

    record = {
        "a": Vec3(jnp.asarray(1.5), jnp.asarray(-2.0), jnp.asarray(3.25)),
        "flag": jnp.asarray(True),
        "k": jnp.asarray(7, jnp.int32),
        "m": jnp.arange(6.0).reshape(2, 3),
        "none": None,
    }
    recs = [jax.tree_util.tree_map(lambda x, i=i: x * (i + 1) if x.dtype != bool else x, record)
            for i in range(4)]  # fmt: skip
    rows = np.stack([np.asarray(jax.flatten_util.ravel_pytree(r)[0]) for r in recs])
    hist = _unravel(rows, record)
    assert hist["none"] is None
    np.testing.assert_array_equal(hist["a"], [[1.5 * i, -2.0 * i, 3.25 * i] for i in range(1, 5)])
    assert hist["flag"].dtype == bool and bool(np.all(hist["flag"]))
    assert hist["k"].dtype == np.int32
    np.testing.assert_array_equal(hist["k"], [7, 14, 21, 28])
    assert hist["m"].shape == (4, 2, 3)
    np.testing.assert_array_equal(hist["m"][2], 3 * np.arange(6.0).reshape(2, 3))


def test_a_block_without_a_history_is_refused():
    roll = make_rollout("C2", "SET1", dt=_DT, t_final=1.0)
    with pytest.raises(ValueError, match="history=True"):
        roll.block(*(None,) * 10)
