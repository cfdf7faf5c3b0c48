"""Disturbances of section V, both earth frame, added on the right of (12).

- ``d_m`` (44)-(46): "modelling uncertainty", a function of the state and reference.
- ``d_s`` (47): slowly varying environmental force (wind, wave, current).

Each is a force element like the sea's or the wind's (:mod:`usvjax.elements.base`):
:class:`ModellingUncertainty` and :class:`EnvironmentalForce`, switchable and scaled per
axis, whose leaves are arrays so a sweep can batch and randomise them. They sit first in
a rollout's tuple of elements (:func:`usvjax.disturbance`,
:mod:`usvjax.elements.plant`). Each force element says which recorded force it joins
(``channel``): d_m's own, or ``d_s``, which the history reports as the sum of (47) and
every other environmental force.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
from jax.typing import ArrayLike

from usvjax.backend.context import PLAIN, StepContext
from usvjax.backend.once import one_call
from usvjax.elements.actuators import smooth_clip
from usvjax.guidance.trajectories import Reference
from usvjax.vec3 import Vec3, Vec3Like, as_vec3

__all__ = [
    "ModellingUncertainty",
    "EnvironmentalForce",
    "modelling_uncertainty",
    "modelling_uncertainty_of_errors",
    "environmental_force",
    "environmental_force_from_phase_trig",
    "smooth_clip",
]


class ModellingUncertainty(NamedTuple):
    """d_m (44)-(46) as a force element (recorded as ``d_m``).

    Attributes:
        scale: (3,) multiplies d_m per axis [x, y, psi] (0 switches an axis off).
    """

    scale: jnp.ndarray
    channel = "d_m"

    def earth_force(self, x) -> Vec3:
        """d_m at the evaluation ``x`` (:class:`~usvjax.elements.PlantInputs`), from its
        tracking errors (:func:`modelling_uncertainty_of_errors`)."""
        return x.ctx.share(modelling_uncertainty_of_errors(x.e, x.e_dot, x.ref, self.scale,
                                                           x.ctx))  # fmt: skip


class EnvironmentalForce(NamedTuple):
    """d_s (47) as a force element (the first of those recorded as ``d_s``).

    Attributes:
        scale: (3,) multiplies d_s per axis (its constant part included).
        phase: (3, 2) radians added to the two harmonics of each axis; zero reproduces
            the paper.
        trig: None, or ``(cos(phase), sin(phase))``: time-invariant, so :meth:`prepare`
            computes them once per rollout, outside the time loop.
    """

    scale: jnp.ndarray
    phase: jnp.ndarray
    trig: tuple | None = None
    channel = "d_s"

    def prepare(self) -> EnvironmentalForce:
        """The element with its phases' cos and sin computed."""
        return self._replace(trig=(jnp.cos(self.phase), jnp.sin(self.phase)))

    def earth_force(self, x) -> Vec3:
        """d_s at time ``x.t`` (:func:`environmental_force_from_phase_trig`)."""
        trig = self.prepare().trig if self.trig is None else self.trig
        return environmental_force_from_phase_trig(x.t, self.scale, *trig)


def modelling_uncertainty(
    eta: Vec3Like,
    eta_dot: Vec3Like,
    ref: Reference,
    scale: Vec3Like,
    ctx: StepContext = PLAIN,
) -> Vec3:
    """d_m (44)-(46). The paper prints [d_mx d_my d_my]; the third entry is d_mpsi.

    Args:
        eta, eta_dot: the plant's pose and earth-frame velocity.
        ref: the reference at the same time.
        scale: per-axis factor (0 switches d_m off).
        ctx: the evaluation's :class:`~usvjax.backend.StepContext` (for the state's
            sin/cos); :data:`~usvjax.backend.PLAIN` outside a rollout.

    Returns:
        A :class:`~usvjax.vec3.Vec3` (``jnp.asarray`` gives the (3,) array).
    """
    e, e_dot = as_vec3(eta) - ref.eta_d, as_vec3(eta_dot) - ref.eta_d_dot
    return modelling_uncertainty_of_errors(e, e_dot, ref, scale, ctx)


def modelling_uncertainty_of_errors(
    e: Vec3Like,
    e_dot: Vec3Like,
    ref: Reference,
    scale: Vec3Like,
    ctx: StepContext = PLAIN,
) -> Vec3:
    """d_m (44)-(46) from the tracking errors: the closed loop's form (it carries e).

    Args:
        e, e_dot: ``eta - eta_d`` and ``eta_dot - eta_d_dot`` (20).
        ref: the reference at the same time.
        scale: per-axis factor (0 switches d_m off).
        ctx: the evaluation's :class:`~usvjax.backend.StepContext`.
    """
    e, e_dot = as_vec3(e), as_vec3(e_dot)
    qd, qd_dot = as_vec3(ref.eta_d), as_vec3(ref.eta_d_dot)
    a = (2.0, 3.0, 0.4)  # cos(eta_d_dot) amplitudes
    b = (1.0, 1.0, 0.3)  # sin(eta_d)
    c = (2.0, 4.0, 4.0)  # sin(eta - eta_d)
    d = (2.0, 2.5, 2.0)  # cos(eta_dot - eta_d_dot)
    # the reference terms are shared by a batch; the state terms are per rollout
    sin_e = e.map(lambda x: ctx.sin_cos(x)[0])
    cos_e_dot = e_dot.map(lambda x: ctx.sin_cos(x)[1])
    dm = a * qd_dot.map(jnp.cos) + b * qd.map(jnp.sin) + c * sin_e + d * cos_e_dot
    return dm * scale


# (47): per axis, offset + A1 sin(w1 pi t + p1) + A2 cos(w2 pi t + p2).
_DS_OFFSET = (15.0, 17.0, 7.0)
_DS_SIN = ((0.2, 0.1, -1.0 / 3.0), (0.3, 0.2, 0.25), (0.5, 0.3, 1.0 / 6.0))  # (A, w, p/pi)
_DS_COS = ((0.3, 0.3, 0.25), (0.4, 0.1, -1.0 / 6.0), (0.15, 0.2, -1.0 / 3.0))


def environmental_force(t: ArrayLike, scale: Vec3Like, phase: ArrayLike) -> Vec3:
    """d_s(t) (47), exactly as printed when ``phase`` is zero. Returns a Vec3.

    Args:
        t: the time [s].
        scale: per-axis factor.
        phase: per-axis phase offsets [rad].
    """
    phase = jnp.asarray(phase)
    return environmental_force_from_phase_trig(t, scale, jnp.cos(phase), jnp.sin(phase))


@one_call  # traced once per shapes: every RK4 stage of every program evaluates it
def environmental_force_from_phase_trig(t, scale, cos_phase, sin_phase) -> Vec3:
    """d_s(t) (47) given cos and sin of the (3, 2) phase offsets.

    ``sin(w t + p + phi) = sin(w t + p) cos(phi) + cos(w t + p) sin(phi)``: the sin/cos of
    time are shared by every member of a batch and the phase's are computed once per
    rollout, so a batch with random phases needs no batched transcendental here.
    """
    axes = []
    for i in range(3):
        a1, w1, p1 = _DS_SIN[i]
        a2, w2, p2 = _DS_COS[i]
        arg1 = w1 * jnp.pi * t + p1 * jnp.pi
        arg2 = w2 * jnp.pi * t + p2 * jnp.pi
        sin1 = jnp.sin(arg1) * cos_phase[i, 0] + jnp.cos(arg1) * sin_phase[i, 0]
        cos2 = jnp.cos(arg2) * cos_phase[i, 1] - jnp.sin(arg2) * sin_phase[i, 1]
        axes.append(_DS_OFFSET[i] + a1 * sin1 + a2 * cos2)
    return Vec3(*axes) * scale
