"""Disturbances of section V, both earth frame, added on the right of (12).

- ``d_m`` (44)-(46): "modelling uncertainty", a function of the state and reference.
- ``d_s`` (47): slowly varying environmental force (wind, wave, current).

Each is switchable and scaled per axis through :class:`DisturbanceParams`, whose
leaves are arrays so a sweep can batch and randomise them. Beside them the plant may meet
an ocean current (:mod:`usvjax.elements.current`: it enters through the relative velocity, not as
a force) and actuators that deliver at most ``max_tau`` per axis; both are None unless
asked for, and then the rollout carries no trace of them (today's numbers, bitwise).
"""

from __future__ import annotations

from typing import Any, NamedTuple

import jax.numpy as jnp
from jax.typing import ArrayLike

from usvjax.backend.context import PLAIN, StepContext
from usvjax.elements.actuators import smooth_clip
from usvjax.elements.current import current_velocity
from usvjax.guidance.trajectories import Reference
from usvjax.validation import as_float_array, broadcast3, check_fields_finite, real
from usvjax.vec3 import Vec3, Vec3Like, as_vec3

__all__ = [
    "DisturbanceParams",
    "disturbance",
    "modelling_uncertainty",
    "modelling_uncertainty_of_errors",
    "environmental_force",
    "environmental_force_from_phase_trig",
    "smooth_clip",
    "check_actuator_step",
]


class DisturbanceParams(NamedTuple):
    """Per-axis amplitude scales (0 switches a term off) and d_s phase offsets.

    Attributes:
        dm_scale: (3,) multiplies d_m (44)-(46) per axis [x, y, psi].
        ds_scale: (3,) multiplies d_s (47) per axis (its constant part included).
        ds_phase: (3, 2) radians added to the two harmonics of each axis of (47);
            zero reproduces the paper.
        current: None, or the (3,) earth-frame current velocity ``(v_cx, v_cy, 0)``
            [m/s] (:func:`~usvjax.elements.current.current_velocity`); the loop's body velocity
            is then the velocity relative to the water.
        max_tau: None, or the (3,) per-axis limit of the delivered body-frame force and
            moment [N, N, N m]: the plant gets ``clip(tau, -max_tau, max_tau)`` of the
            controller's commanded tau (both are recorded).
        tau_smoothing: None (a hard clip), or (3,) widths w [N, N, N m] of a smooth one
            for gradients, ``tau - w softplus((tau - m) / w) + w softplus((-m - tau) / w)``:
            the identity within a few w of the limits, never more than ``w ln 2`` from
            the clip (:func:`smooth_clip`).
        waves: None, or a realised sea (:class:`~usvjax.elements.waves.WaveParams`): its
            first-order force joins d_s (47) on the plant.
        wind: None, or a realised wind (:class:`~usvjax.elements.wind.WindParams`): its force
            and moment join d_s (47) on the plant.
        thrusters: None, or a thruster layout (:class:`~usvjax.elements.allocation.Thrusters`):
            the command is allocated to it and each thrust clipped to its limit.
        tau_time_constant: None (thrusters deliver at once), or (3,) time constants T
            [s] of first-order thrusters (:mod:`usvjax.elements.actuators`).
        tau_rate_limit: None, or (3,) bounds of the delivered force's rate [N/s, N/s,
            N m/s] (needs ``tau_time_constant``).
        noise: None, or the sensors' noise (:class:`~usvjax.elements.sensors.SensorNoise`): the
            controller sees a noisy pose and velocity.
        current_variation: None (a constant current), or the Gauss-Markov fluctuation
            of its speed (:class:`~usvjax.elements.current.CurrentVariation`; needs ``current``).
        elements: further force elements (:mod:`usvjax.elements`), each a pytree with
            ``earth_force(x)``; their forces join d_s (47) after the sea's and the wind's.
    """

    dm_scale: jnp.ndarray
    ds_scale: jnp.ndarray
    ds_phase: jnp.ndarray
    current: jnp.ndarray | None = None
    max_tau: jnp.ndarray | None = None
    tau_smoothing: jnp.ndarray | None = None
    waves: Any = None
    noise: Any = None
    tau_time_constant: jnp.ndarray | None = None
    tau_rate_limit: jnp.ndarray | None = None
    wind: Any = None
    thrusters: Any = None
    current_variation: Any = None
    elements: tuple = ()


def disturbance(
    dm: bool | float = True,
    ds: bool | float = True,
    ds_phase=None,
    current=None,
    max_tau=None,
    waves=None,
    noise=None,
    tau_smoothing=None,
    time_constant=None,
    rate_limit=None,
    wind=None,
    thrusters=None,
    current_variation=None,
    elements=(),
) -> DisturbanceParams:
    """Build disturbance settings: ``dm``/``ds`` are on/off flags or scale factors.

    Args:
        dm: d_m (44)-(46) on (True), off (False), or a scale (a number or three).
        ds: d_s (47) likewise.
        ds_phase: per-axis phase offsets [rad] of d_s's sinusoids (None: the paper's zero).
        current: None, or ``(V_c [m/s], beta_c [rad])``: a constant current flowing
            towards beta_c (:mod:`usvjax.elements.current`).
        max_tau: None, or the per-axis limit of the delivered force and moment (a
            positive number or three).
        waves: None, or a :class:`~usvjax.elements.waves.WaveParams`
            (:func:`~usvjax.elements.waves.wave_components`).
        noise: None, or a :class:`~usvjax.elements.sensors.SensorNoise`
            (:func:`~usvjax.elements.sensors.sensor_noise`).
        tau_smoothing: None for a hard clip at ``max_tau``, or the width of a smooth one
            relative to ``max_tau`` (e.g. 0.01), for gradients through saturation.
        time_constant: None, or the thrusters' time constant T [s] (a positive number
            or three): the delivered force lags the command (:mod:`usvjax.elements.actuators`).
        rate_limit: None, or the bound of the delivered force's rate (a positive number
            or three) [N/s, N/s, N m/s]; needs ``time_constant``.
        wind: None, or a :class:`~usvjax.elements.wind.WindParams`
            (:func:`~usvjax.elements.wind.wind_components`).
        thrusters: None, or a :class:`~usvjax.elements.allocation.Thrusters`
            (:func:`~usvjax.elements.allocation.thrusters`).
        current_variation: None, or a :class:`~usvjax.elements.current.CurrentVariation`
            (:func:`~usvjax.elements.current.gauss_markov_current`): the current's speed varies
            about its mean (needs ``current``).
        elements: further force elements (:mod:`usvjax.elements`), e.g. a
            :class:`~usvjax.elements.wave_drift.WaveDrift` (which needs ``waves``).

    >>> from usvjax import disturbance
    >>> disturbance(dm=False).dm_scale.tolist()
    [0.0, 0.0, 0.0]
    """
    dm_scale = broadcast3(float(dm) if isinstance(dm, bool) else dm, "dm (d_m scale)")
    ds_scale = broadcast3(float(ds) if isinstance(ds, bool) else ds, "ds (d_s scale)")
    phase = jnp.zeros((3, 2)) if ds_phase is None else as_float_array(ds_phase, "ds_phase")
    if phase.shape != (3, 2):
        raise ValueError(f"ds_phase must have shape (3, 2), got {phase.shape}")
    params = DisturbanceParams(jnp.asarray(dm_scale), jnp.asarray(ds_scale), jnp.asarray(phase))
    check_fields_finite(params, "disturbance.")
    if current is not None:
        if not isinstance(current, (tuple, list)) or len(current) != 2:
            raise ValueError(f"current must be (speed, direction [rad]), got {current!r}")
        speed = real(current[0], "current speed", nonnegative=True)
        direction = real(current[1], "current direction")
        params = params._replace(current=jnp.asarray(current_velocity(speed, direction)))
    if max_tau is not None:
        params = params._replace(max_tau=_positive3(max_tau, "max_tau"))
    if tau_smoothing is not None:
        if max_tau is None:
            raise ValueError("tau_smoothing needs max_tau (it smooths the clip there)")
        width = real(tau_smoothing, "tau_smoothing", positive=True, maximum=1.0)
        params = params._replace(tau_smoothing=params.max_tau * width)
    if time_constant is not None:
        params = params._replace(tau_time_constant=_positive3(time_constant, "time_constant"))
    if rate_limit is not None:
        if time_constant is None:
            raise ValueError("rate_limit needs time_constant (it bounds the thrusters' lag)")
        params = params._replace(tau_rate_limit=_positive3(rate_limit, "rate_limit"))
    if waves is not None:
        from usvjax.elements.waves import WaveParams

        if not isinstance(waves, WaveParams):
            raise ValueError(f"waves must be a WaveParams, got {type(waves).__name__}")
        check_fields_finite(waves, "waves.")
        params = params._replace(waves=waves)
    if wind is not None:
        from usvjax.elements.wind import WindParams

        if not isinstance(wind, WindParams):
            raise ValueError(f"wind must be a WindParams, got {type(wind).__name__}")
        check_fields_finite(wind, "wind.")
        params = params._replace(wind=wind)
    if current_variation is not None:
        from usvjax.elements.current import CurrentVariation

        if not isinstance(current_variation, CurrentVariation):
            raise ValueError("current_variation must be a CurrentVariation, got "
                             f"{type(current_variation).__name__}")  # fmt: skip
        if current is None:
            raise ValueError("current_variation needs current (the mean it varies about)")
        check_fields_finite(current_variation, "current_variation.")
        params = params._replace(current_variation=current_variation)
    if thrusters is not None:
        from usvjax.elements.allocation import Thrusters

        if not isinstance(thrusters, Thrusters):
            raise ValueError(f"thrusters must be a Thrusters, got {type(thrusters).__name__}")
        params = params._replace(thrusters=thrusters)
    if noise is not None:
        from usvjax.elements.sensors import SensorNoise

        if not isinstance(noise, SensorNoise):
            raise ValueError(f"noise must be a SensorNoise, got {type(noise).__name__}")
        params = params._replace(noise=noise)
    if elements:
        from usvjax.elements import check_elements

        elements = check_elements(elements)
        for el in elements:
            check_fields_finite(el, f"{type(el).__name__}.")
            needs = getattr(el, "needs", ())
            for field in needs:
                if getattr(params, field) is None:
                    raise ValueError(f"{type(el).__name__} needs {field}")
        params = params._replace(elements=elements)
    return params


def check_actuator_step(dist: DisturbanceParams, dt: float) -> None:
    """Refuse thruster time constants below the RK4 step ``dt`` (the lag's mode -1/T
    leaves RK4's stability region, |dt / T| < 2.78, soon after).

    Args:
        dist: the disturbance settings.
        dt: the RK4 step [s].
    """
    if dist.tau_time_constant is None:
        return
    T = min(float(v) for v in jnp.ravel(dist.tau_time_constant))
    if T < dt:
        raise ValueError(f"thruster time_constant {T} s is below the RK4 step dt = {dt} s")


def _positive3(value, name: str) -> jnp.ndarray:
    values = broadcast3(value, name)
    for v in values:
        real(float(v), name, positive=True)
    return jnp.asarray(values)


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
