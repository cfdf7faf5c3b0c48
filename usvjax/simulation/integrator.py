"""Fixed-step classical RK4, and the step that splits at a right-hand side's joints.

Why fixed-step: every rollout of a batch then takes the same steps, so ``vmap`` and
``lax.scan`` stay dense and a gradient through the loop is the gradient of one fixed
program (docs/design.md section 7). The joints of a piecewise reference (SET2's T1..T5) are
handled by splitting the step there, which keeps RK4's fourth order.
"""

from __future__ import annotations

import jax
import jax.flatten_util
import jax.numpy as jnp

__all__ = ["rk4_step", "rk4_step_with_breaks"]


#: RK4's Butcher tableau: the stage times c_i and the weights b_i (times 6).
_C = (0.0, 0.5, 0.5, 1.0)
_B6 = (1.0, 2.0, 2.0, 1.0)


def rk4_step(f, t, y, dt, loop_stages: bool = False, aux_shape=None):
    """One classical RK4 step of ``dy/dt = f(t, y)[0]``.

    ``k_i = f(t + c_i dt, y + a_i dt k_{i-1})`` with ``c = a = (0, 1/2, 1/2, 1)`` and
    ``y_next = y + dt/6 (k1 + 2 k2 + 2 k3 + k4)``.

    Args:
        f: the right-hand side ``f(t, y) -> (dy/dt, aux)``; ``dy/dt`` has ``y``'s structure.
        t: the step's start time.
        y: the state pytree at ``t``.
        dt: the step.
        loop_stages: evaluate the four stages as a ``lax.scan`` over one copy of ``f``
            instead of four inlined copies (the same arithmetic; a performance device,
            chosen by :func:`usvjax.backend.loops_stages`).
        aux_shape: ``jax.eval_shape`` of ``f``'s aux, where the caller has it (the looped
            stages carry the aux; without it ``f`` is traced once more for its shape).

    Returns:
        ``(y at t + dt, aux of f at (t, y))``.
    """
    tree_map = jax.tree_util.tree_map
    if not loop_stages:
        k1, aux = f(t, y)
        acc = k1
        k = k1
        for c, b6 in zip(_C[1:], _B6[1:], strict=True):
            k, _ = f(t + c * dt, tree_map(lambda y0, kk, h=c * dt: y0 + h * kk, y, k))
            acc = tree_map(lambda a, kk, w=b6: a + w * kk, acc, k)
        return tree_map(lambda y0, a: y0 + (dt / 6.0) * a, y, acc), aux

    dtype = jnp.result_type(t, float)
    c, b6 = jnp.asarray(_C, dtype), jnp.asarray(_B6, dtype)
    c_next = jnp.asarray(_C[1:] + (0.0,), dtype)
    aux0 = _zeros(jax.eval_shape(f, t, y)[1] if aux_shape is None else aux_shape)
    # the aux (a history's record: some 25 scalars) as one carried vector: on XLA:CPU a
    # loop pays per carried value and trip
    aux0, unravel = jax.flatten_util.ravel_pytree(aux0)

    def stage(carry, i):
        y_i, acc, aux = carry
        k, aux_i = f(t + c[i] * dt, y_i)
        first = i == 0
        acc = tree_map(lambda a, kk: jnp.where(first, kk, a + b6[i] * kk), acc, k)
        aux = jnp.where(first, jax.flatten_util.ravel_pytree(aux_i)[0], aux)
        y_i = tree_map(lambda y0, kk: y0 + (c_next[i] * dt) * kk, y, k)
        return (y_i, acc, aux), None

    acc0 = tree_map(jnp.zeros_like, y)
    (_, acc, aux), _ = jax.lax.scan(stage, (y, acc0, aux0), jnp.arange(4))
    return tree_map(lambda y0, a: y0 + (dt / 6.0) * a, y, acc), unravel(aux)


def _zeros(shapes):
    return jax.tree_util.tree_map(lambda s: jnp.zeros(s.shape, s.dtype), shapes)


def rk4_step_with_breaks(
    f, t, y, dt, breakpoints: tuple[float, ...] = (), loop_stages: bool = False
):
    """RK4 step that splits at a breakpoint of the right-hand side inside (t, t + dt).

    SET2's reference changes its heading rate and acceleration at its joints, which fall
    between grid points (T2 = 10 + 5 pi is irrational). Stepping across such a jump costs
    RK4 its order; splitting there keeps RK4's order. The grid (and so every metric) is
    unchanged. A part that starts at a joint starts just right of it, so that its first
    stage sees the new piece: this holds for the second part of a split step and for a
    step whose grid point is the joint (SET2's T1 = 10 is one at dt = 1e-3), whose first
    stage would otherwise use the old piece's acceleration and cost RK4 its order
    (``tests/simulation/test_scipy_reference.py`` checks both against ``solve_ivp``). ``t`` is the
    same for every member of a batch, so under ``vmap`` the loop's trip count stays
    unbatched.

    Args:
        f: the right-hand side ``f(t, y) -> (dy/dt, aux)``.
        t: the step's start time (a traced scalar).
        y: the state pytree at ``t``.
        dt: the step.
        breakpoints: the times where ``f`` jumps, sorted: a tuple, or an array whose
            length is static and values traced (a waypoint path's joints).
        loop_stages: as in :func:`rk4_step`.

    Returns:
        ``(y at t + dt, aux of f at the step's start)``.
    """
    if len(breakpoints) == 0:
        return rk4_step(f, t, y, dt, loop_stages)
    bps = jnp.asarray(breakpoints, dtype=jnp.result_type(t))
    inf = jnp.asarray(jnp.inf, bps.dtype)
    t0 = jnp.where(jnp.any(bps == t), jnp.nextafter(t, inf), t)
    inside = (bps > t) & (bps < t + dt)
    split = jnp.any(inside)
    b = jnp.min(jnp.where(inside, bps, jnp.inf))
    b_right = jnp.nextafter(b, inf)
    # One RK4 body in a scan of two parts, the second skipped by a cond unless the step
    # splits (not a cond of two copies: the compiled program stays small). A scan of
    # fixed length, not a loop of one or two trips: reverse mode (tuning) needs static
    # trip counts.
    starts = jnp.stack([t0, jnp.where(split, b_right, t + dt)])
    ends = jnp.stack([jnp.where(split, b, t + dt), t + dt])
    aux_shape = jax.eval_shape(f, t, y)[1]

    flat0, unravel = jax.flatten_util.ravel_pytree(_zeros(aux_shape))  # as in rk4_step

    def part(carry, i):
        def run(carry):
            y, aux = carry
            y_next, aux_i = rk4_step(f, starts[i], y, ends[i] - starts[i], loop_stages, aux_shape)
            aux = jnp.where(i == 0, jax.flatten_util.ravel_pytree(aux_i)[0], aux)
            return y_next, aux

        return jax.lax.cond((i == 0) | split, run, lambda carry: carry, carry), None

    y_next, flat = jax.lax.scan(part, (y, flat0), jnp.arange(2))[0]
    return y_next, unravel(flat)
