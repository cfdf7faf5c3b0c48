"""The performance devices, behind one seam.

The equations (controllers, disturbances, trajectories, the vessel) are written once,
readably; how they run fast lives here and only here:

- :mod:`usvjax.backend.context`: the :class:`StepContext` a law receives (shared values,
  the heading, trig);
- :mod:`usvjax.backend.fusion`: ``lax.cond`` fusion boundaries for XLA:CPU;
- :mod:`usvjax.backend.trig`: float64 sin/cos as vectorisable polynomials;
- :mod:`usvjax.backend.compile`: ``jit`` with the backend's compiler options.

The structure-of-arrays :class:`~usvjax.vec3.Vec3` is the one device the equations see,
as their vector type (with frame-named accessors).
"""

from usvjax.backend.compile import compiler_options, jit
from usvjax.backend.context import PLAIN, StepContext

__all__ = ["PLAIN", "StepContext", "compiler_options", "jit"]
