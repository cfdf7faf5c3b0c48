"""The performance devices, behind one seam.

The equations (controllers, disturbances, trajectories, the vessel) are written once,
readably; how they run fast lives here and only here:

- :mod:`usvjax.backend.context`: the :class:`StepContext` a law receives (shared values,
  the heading, trig);
- :mod:`usvjax.backend.fusion`: ``lax.cond`` fusion boundaries for XLA:CPU;
- :mod:`usvjax.backend.trig`: float64 sin/cos as vectorisable polynomials;
- :mod:`usvjax.backend.compile`: ``jit`` with the backend's compiler options;
- :func:`loops_stages`: RK4's stages as a loop over one compiled right-hand side;
- :mod:`usvjax.backend.carry`: a batched rollout's initial carry batched like its state,
  so that ``vmap`` batches the loop body once;
- :func:`boundaries_pay`: from which batch a forward rollout places the boundaries;
- :mod:`usvjax.backend.once`: the closed loop's evaluations traced once per rollout, and
  pure functions kept one call in the jaxpr (``one_call``: the trig polynomial, the RBF
  features, d_s);
- :mod:`usvjax.backend.runtime`: the XLA:CPU option that compiles a small loop as one
  kernel, set in ``XLA_FLAGS`` when usvjax is imported, before JAX's CPU client starts;
- :mod:`usvjax.backend.shutdown`: a finished command's exit, without freeing its compiled
  programs one by one;
- :mod:`usvjax.backend.heap`: the garbage collector set for a process that traces, by
  the ``usvjax`` command (never by importing usvjax);
- :mod:`usvjax.backend.memo`: small results (the step-size check's eigenvalues) kept
  beside the compilation cache, keyed by their inputs' bits and usvjax's sources.

The CPU devices apply only on XLA:CPU (:func:`devices_for`): on a GPU or TPU a rollout
gets :data:`GENERIC`, the plain formulation (``jnp`` trig, no boundaries), and ``jit``
passes no compiler options.

The structure-of-arrays :class:`~usvjax.vec3.Vec3` is the one device the equations see,
as their vector type (with frame-named accessors).
"""

from usvjax.backend.runtime import configure_xla_cpu

configure_xla_cpu()  # first: the CPU client reads XLA_FLAGS once, when it starts

from usvjax.backend.compile import compiler_options, jit  # noqa: E402
from usvjax.backend.context import (  # noqa: E402
    GENERIC,
    PLAIN,
    GenericContext,
    StepContext,
    boundaries_pay,
    devices_for,
    loops_stages,
)  # fmt: skip

__all__ = [
    "GENERIC", "PLAIN", "GenericContext", "StepContext", "boundaries_pay", "compiler_options",
    "devices_for", "jit", "loops_stages",
]  # fmt: skip
