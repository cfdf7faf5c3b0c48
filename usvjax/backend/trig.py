"""sin and cos from elementwise arithmetic, so XLA:CPU can vectorize them.

XLA:CPU lowers ``jnp.sin``/``jnp.cos`` (float64 and float32) to one call of the C library's scalar
``sin``/``cos`` (or ``sincos``) per element: the relocations of the compiled kernels
name them, while ``exp`` is inlined as a vector polynomial, so a batched rollout spent
much of its time in scalar calls (the figures are in ``benchmarks/README.md``). The
sin/cos shared by a batch (reference, time-only terms) stay ``jnp``: one call per step
for the whole batch.

Method (as in FreeBSD's msun, by K.C. Ng and B. Evans): Cody-Waite reduction
``r = x - k pi/2`` with ``k = rint(2x/pi)`` and pi/2 split in two 33-bit parts (``k``
times each is exact for ``|k| < 2^20``) and a tail, then the minimax polynomials of
``__kernel_sin``/``__kernel_cos`` on ``|r| <= pi/4`` and the quadrant ``k mod 4``.
Within 2 ulp of NumPy (``tests/backend/test_trig.py`` checks 2e5 random points up to 1e5).
Beyond ``|x| ~ 1.6e6`` the reduction loses digits (an error of about ``|x| 1e-16``);
the simulator's states are far below that unless a rollout has diverged. Non-finite
inputs give NaN, as ``jnp.sin`` does.

float32 (x64 off) uses Cephes' ``sinf``/``cosf`` (S. L. Moshier): the same reduction with
pi/2 in three float32 parts (the first of 8 bits, so ``k`` times it is exact for
``|k| < 2^16``) and degree-7/8 polynomials on ``|r| <= pi/4``; within 2 ulp of the
correctly rounded float32 sin/cos up to ``|x| = 3e3``, and within 2.4e-7 absolute up to
``1e4`` (``tests/backend/test_trig.py``); the simulator's per-rollout arguments (heading, errors)
are far below that. Other dtypes fall back to
``jnp.sin``/``jnp.cos``.

The derivatives are defined as ``d sin = cos dx``, ``d cos = -sin dx`` with these same
functions (``custom_jvp``), not by differentiating the polynomials.
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from usvjax.backend.fusion import materialize
from usvjax.backend.once import one_call

__all__ = ["sin_cos", "sin", "cos"]

_TWO_OVER_PI = 6.36619772367581382433e-01
# pi/2 = _PIO2_1 + _PIO2_2 + _PIO2_3: two 33-bit parts (k times each is exact for
# |k| < 2^20) and a 53-bit tail
_PIO2_1 = 1.57079632673412561417e00
_PIO2_2 = 6.07710050630396597660e-11
_PIO2_3 = 2.02226624879595063154e-21

# __kernel_sin: sin(r) ~ r + r^3 (S1 + z S2 + ... + z^5 S6), z = r^2
_S1 = -1.66666666666666324348e-01
_S2 = 8.33333333332248946124e-03
_S3 = -1.98412698298579493134e-04
_S4 = 2.75573137070700676789e-06
_S5 = -2.50507602534068634195e-08
_S6 = 1.58969099521155010221e-10
# __kernel_cos: cos(r) ~ 1 - z/2 + z^2 (C1 + z C2 + ... + z^5 C6)
_C1 = 4.16666666666666019037e-02
_C2 = -1.38888888888741095749e-03
_C3 = 2.48015872894767294178e-05
_C4 = -2.75573143513906633035e-07
_C5 = 2.08757232129817482790e-09
_C6 = -1.13596475577881948265e-11


def _kernels(r):
    """sin(r), cos(r) for |r| <= pi/4 (FreeBSD k_sin.c, k_cos.c without the tail term)."""
    z = r * r
    sin_r = r + (z * r) * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * _S6)))))
    poly_c = z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * _C6)))))
    half_z = 0.5 * z
    w = 1.0 - half_z
    # 1 - z/2 + z^2 p(z), summed so the rounding of 1 - z/2 is not lost
    cos_r = w + (((1.0 - w) - half_z) + z * poly_c)
    return sin_r, cos_r


# Cephes sinf.c: pi/2 = _PIO2_F1 + _PIO2_F2 + _PIO2_F3 (Cephes' DP1..DP3, doubled)
_PIO2_F1 = 1.5703125
_PIO2_F2 = 4.837512969970703125e-4
_PIO2_F3 = 7.54978995489188216e-8


def _kernels_f32(r):
    """sin(r), cos(r) for |r| <= pi/4 in float32 (Cephes sinf.c, cosf.c polynomials)."""
    z = r * r
    sin_r = r + (z * r) * (-1.6666654611e-1 + z * (8.3321608736e-3 + z * -1.9515295891e-4))
    poly_c = 4.166664568298827e-2 + z * (-1.388731625493765e-3 + z * 2.443315711809948e-5)
    cos_r = (1.0 - 0.5 * z) + (z * z) * poly_c
    return sin_r, cos_r


# Traced once per shape and dtype, and kept a call in the jaxpr (not inlined): a rollout
# calls sin_cos dozens of times per step, and an inlined copy at each call would be one
# more stretch of the polynomial for vmap, differentiation and lowering to walk. XLA
# inlines the calls before it optimises, so the compiled program is the same
# (benchmarks/trace_work.py counts the equations; docs/performance.md).
@one_call
def _sin_cos_poly(x):
    if x.dtype == jnp.float32:
        k = jnp.round(x * jnp.float32(_TWO_OVER_PI))
        r = ((x - k * _PIO2_F1) - k * _PIO2_F2) - k * _PIO2_F3
        sin_r, cos_r = _kernels_f32(r)
    else:
        k = jnp.round(x * _TWO_OVER_PI)
        r = ((x - k * _PIO2_1) - k * _PIO2_2) - k * _PIO2_3
        sin_r, cos_r = _kernels(r)
    quadrant = k - 4.0 * jnp.floor(k * 0.25)  # k mod 4 in {0, 1, 2, 3}, exact
    odd = (quadrant == 1.0) | (quadrant == 3.0)
    s = jnp.where(odd, cos_r, sin_r)
    c = jnp.where(odd, sin_r, cos_r)
    s = jnp.where(quadrant >= 2.0, -s, s)
    c = jnp.where((quadrant == 1.0) | (quadrant == 2.0), -c, c)
    return s, c


@jax.custom_jvp
def _sin_cos(x):
    return _sin_cos_poly(x)


@_sin_cos.defjvp
def _sin_cos_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    s, c = _sin_cos(x)
    return (s, c), (c * dx, -s * dx)


@functools.partial(jax.custom_jvp, nondiff_argnums=(2,))
def _sin_cos_shared(x, token, boundary):
    s_c = _sin_cos(x)
    return materialize(s_c, token) if boundary else s_c


@_sin_cos_shared.defjvp
def _sin_cos_shared_jvp(boundary, primals, tangents):
    # The derivative's coefficients (cos, -sin) are a fusion boundary: fused, XLA
    # recomputed the polynomials inside every consumer of a coefficient (the count of
    # range reductions before and after is in benchmarks/README.md). The primal keeps
    # its own form, so the forward loop of value-and-grad, which needs no
    # coefficients, gets no extra boundary.
    (x, token), (dx, _) = primals, tangents
    s, c = materialize(_sin_cos(x), token)
    primal = (s, c) if boundary else _sin_cos(x)
    return primal, (c * dx, -s * dx)


def sin_cos(x, token=None, *, boundary=False):
    """``(sin(x), cos(x))`` elementwise, sharing one range reduction (module docstring).

    ``token`` (a traced unbatched scalar, the simulation time; see
    :func:`usvjax.backend.fusion.materialize`) puts a fusion boundary on the derivative's
    coefficients when the pair is differentiated, and with ``boundary=True`` on the
    pair itself. Same values either way.
    """
    x = jnp.asarray(x)
    if x.dtype not in (jnp.float64, jnp.float32):
        s_c = jnp.sin(x), jnp.cos(x)
        return materialize(s_c, token) if boundary else s_c
    if token is None or not isinstance(token, jax.core.Tracer):
        return _sin_cos(x)
    return _sin_cos_shared(x, token, boundary)


def sin(x, token=None):
    """``sin(x)`` elementwise; see :func:`sin_cos`."""
    return sin_cos(x, token)[0]


def cos(x, token=None):
    """``cos(x)`` elementwise; see :func:`sin_cos`."""
    return sin_cos(x, token)[1]
