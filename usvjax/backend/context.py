"""The one thing the equations see of the performance devices: a :class:`StepContext`.

A controller law, a disturbance model or the closed loop asks the context for the
heading's cos/sin pair (:meth:`StepContext.heading`), for other sines and cosines
(:meth:`StepContext.sin_cos`), and to share an intermediate value among its consumers
(:meth:`StepContext.share`, :meth:`StepContext.share_cotangent`). What that costs or
saves is the backend's business: on XLA:CPU inside a batched rollout, sharing is a
fusion boundary (:mod:`usvjax.backend.fusion`) and the trig is vectorisable
polynomials (:mod:`usvjax.backend.trig`); with :data:`PLAIN` sharing is the identity.
The numbers are the same either way (tests check it), so a law reads as its equations
with ``ctx.share(...)`` marking where a value is reused.

Why a context object and not flags: the equations then never name a token, a fusion
pass or XLA, and a new performance device changes this module, not every law (the
same split as equinox's ``filter_jit`` beside plain modules, or diffrax's solvers beside
its terms).
"""

from __future__ import annotations

from typing import Any

import jax.numpy as jnp

from usvjax.backend.fusion import materialize, materialize_cotangent
from usvjax.backend.trig import sin_cos
from usvjax.vessels.hull import Heading

__all__ = ["StepContext", "GenericContext", "PLAIN", "GENERIC", "devices_for", "loops_stages"]


class StepContext:
    """What one evaluation of the right-hand side offers the equations.

    Args:
        token: an unbatched traced scalar that is finite at run time (the stage's time)
            to turn the boundaries on, or None for none.
    """

    __slots__ = ("_token",)

    def __init__(self, token: Any = None):
        self._token = token

    @property
    def boundaries(self) -> bool:
        """Whether :meth:`share` places real boundaries."""
        return self._token is not None

    def heading(self, psi) -> Heading:
        """cos and sin of ``psi``, computed once for every rotation (5)-(6) that uses them."""
        s, c = sin_cos(psi, self._token, boundary=True)
        return Heading(c, s)

    def sin_cos(self, x):
        """``(sin(x), cos(x))`` elementwise, one range reduction for both."""
        return sin_cos(x, self._token)

    def share(self, tree):
        """``tree`` unchanged; computed once however many consumers read it."""
        return materialize(tree, self._token)

    def share_cotangent(self, tree):
        """``tree`` unchanged; under differentiation its (co)tangent is formed once."""
        return materialize_cotangent(tree, self._token)


#: No boundaries: for tests, for evaluations outside a rollout, and outside ``jit``.
PLAIN = StepContext()


class GenericContext(StepContext):
    """The plain formulation: ``jnp`` sin/cos and no sharing devices.

    For GPU and TPU, where sin/cos are native vector instructions and a ``lax.cond``
    boundary would split every step into many small kernels instead of saving work.
    The numbers equal the CPU devices' to rounding (the trig differs by <= 2 ulp).
    """

    __slots__ = ()

    @property
    def boundaries(self) -> bool:
        return False

    def heading(self, psi) -> Heading:
        return Heading.of(psi)

    def sin_cos(self, x):
        return jnp.sin(x), jnp.cos(x)

    def share(self, tree):
        return tree

    def share_cotangent(self, tree):
        return tree


#: The plain formulation (see :class:`GenericContext`).
GENERIC = GenericContext()


def devices_for(backend: str | None = None) -> str:
    """Which performance devices a backend gets: ``"cpu"`` (fusion boundaries,
    polynomial trig) on XLA:CPU, ``"generic"`` (the plain formulation) elsewhere.

    Args:
        backend: a JAX platform name ("cpu", "gpu", "cuda", "rocm", "tpu"), ``"generic"``,
            or None for JAX's default backend.
    """
    if backend is None:
        import jax

        backend = jax.default_backend()
    if not isinstance(backend, str):
        raise ValueError(f"backend must be a platform name, got {backend!r}")
    return "cpu" if backend.lower() == "cpu" else "generic"


def loops_stages(devices: str, boundaries: bool, single: bool = False) -> bool:
    """Whether RK4's four stages run as a ``lax.scan`` over one copy of the right-hand
    side (:func:`usvjax.simulation.integrator.rk4_step`) rather than four inlined copies.

    On XLA:CPU without fusion boundaries (a small batch) the inlined copies give XLA four
    times the fusion work and recomputation, and the loop compiles in a fraction of the
    time and differentiates faster. A single rollout loops its stages with the
    boundaries on: without them XLA fused a stage's shared values (the control law, the
    trig) into the kernel of every state derivative that reads them, and with them the
    program is smaller and compiles and loads sooner. A batch with boundaries
    keeps the inlined stages: there (1,024 members) the loop cost throughput. On other
    backends (the plain formulation) the stages stay inlined. The figures are in
    ``benchmarks/README.md`` (``benchmarks/single_rollout.py``).

    Args:
        devices: ``"cpu"`` or ``"generic"`` (:func:`devices_for`).
        boundaries: whether the evaluations place fusion boundaries.
        single: whether the rollout is one, not ``vmap``-ed over a batch.
    """
    if devices not in ("cpu", "generic"):
        raise ValueError(f"devices must be 'cpu' or 'generic', got {devices!r}")
    return devices == "cpu" and (single or not boundaries)


#: The smallest batch whose vmapped forward rollout runs faster with fusion boundaries
#: on XLA:CPU (:func:`boundaries_pay`).
BOUNDARIES_MIN_BATCH = 16


def boundaries_pay(batch: int) -> bool:
    """Whether a forward rollout ``vmap``-ed over ``batch`` members should place fusion
    boundaries (and inline RK4's stages, :func:`loops_stages`) on XLA:CPU.

    From 16 members they speed it up; below, the program without them runs as fast or
    faster and compiles in about 60 % of the time. C4 on SET1, dt = 2e-3, 10 s, float64,
    with / without: 4 members 0.29 / 0.16 s a run, 9.3 / 6.6 s to compile; 16 members
    0.21 / 0.35 s, 9.8 / 5.3 s; 32 members 0.33 / 0.44 s, 9.6 / 5.7 s (docs/performance.md).

    Args:
        batch: the members of the ``vmap``.
    """
    return int(batch) >= BOUNDARIES_MIN_BATCH
