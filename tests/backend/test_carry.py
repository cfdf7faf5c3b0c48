"""usvjax.backend.carry: a loop's initial carry batched like its state, its values unchanged."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from usvjax.backend.carry import batched_like


def test_the_values_are_unchanged_bit_for_bit():
    tree = (jnp.array([-0.0, np.nan, np.inf, 1.5]), jnp.array(True), jnp.array(3))
    # one compiled program, not one per eager operation
    out = jax.jit(batched_like)(tree, jnp.array([np.nan, 2.0]))  # whatever the reference holds
    for a, b in zip(tree, out, strict=True):
        assert a.dtype == b.dtype and np.asarray(a).tobytes() == np.asarray(b).tobytes()
    assert batched_like(tree, ()) is tree  # nothing to batch like


def test_under_vmap_each_leaf_is_batched_wherever_the_reference_is():
    # traced only (eval_shape): vmap checks out_axes while tracing, nothing compiles
    xs = jax.ShapeDtypeStruct((3,), jnp.float64)
    start = (jnp.zeros(()), jnp.zeros((), bool))
    # a constant stays unbatched under vmap: out_axes=None accepts it
    jax.eval_shape(jax.vmap(lambda x: start, out_axes=None), xs)
    with pytest.raises(ValueError, match="out_axes"):
        jax.eval_shape(jax.vmap(lambda x: batched_like(start, x), out_axes=None), xs)
    # a reference that is not batched leaves the carry unbatched
    jax.eval_shape(jax.vmap(lambda x: batched_like(start, jnp.ones(2)), out_axes=None), xs)
