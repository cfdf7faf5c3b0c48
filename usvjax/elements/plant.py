"""What acts on the plant in one rollout: one tuple of typed elements
(:mod:`usvjax.elements.base`), the paper's d_m (44)-(46) and d_s (47) among them.

:class:`DisturbanceParams` holds ``elements``: every element of the rollout, built in or
registered, each a pytree whose numbers are leaves. The closed loop folds over that
tuple by role (:mod:`usvjax.elements.of_disturbance`); it names no element. The tuple's
layout is fixed, so that each role meets its elements in the order it applies them::

    d_m (44)-(46), d_s (47), sea, wind, current, thruster lag, sensor noise,
    the registered elements,
    thruster allocation, force limit

(forces: d_m; then d_s, the sea's, the wind's and the registered ones, which the history
reports together as ``d_s``; the command chain: the registered command elements, the
allocation, the limit; the state elements: the lag, then the registered ones; the
measurement: the noise, then the registered ones).

The built-in elements are also read and replaced by name (``dist.waves``,
``dist.dm_scale``, ``dist._replace(waves=...)``, ``dist.max_tau``), the names of
:func:`disturbance`'s arguments: a view of the tuple, not a second store.
"""

from __future__ import annotations

from typing import NamedTuple

import jax.numpy as jnp
import numpy as np

from usvjax.elements.actuators import ForceLimit, ThrusterLag
from usvjax.elements.allocation import Thrusters
from usvjax.elements.current import Current, CurrentVariation, current_velocity
from usvjax.elements.disturbances import EnvironmentalForce, ModellingUncertainty
from usvjax.elements.sensors import SensorNoise
from usvjax.elements.waves import WaveParams
from usvjax.elements.wind import WindParams
from usvjax.validation import as_float_array, broadcast3, check_fields_finite, check_finite, real

__all__ = ["DisturbanceParams", "disturbance", "BUILT_IN_ELEMENTS", "check_actuator_step"]

#: The built-in elements by name, in the tuple's layout; ``None`` marks where the
#: registered elements go.
_LAYOUT = ("d_m", "d_s", "waves", "wind", "current", "lag", "noise", None, "thrusters", "limit")
#: name -> type of each built-in element.
BUILT_IN_ELEMENTS = {
    "d_m": ModellingUncertainty, "d_s": EnvironmentalForce, "waves": WaveParams,
    "wind": WindParams, "current": Current, "lag": ThrusterLag, "noise": SensorNoise,
    "thrusters": Thrusters, "limit": ForceLimit,
}  # fmt: skip
_NAME_OF = {kind: name for name, kind in BUILT_IN_ELEMENTS.items()}
# the settings read and replaced by name that are a field of a built-in element
_PARTS = {
    "dm_scale": ("d_m", "scale"), "ds_scale": ("d_s", "scale"), "ds_phase": ("d_s", "phase"),
    "current": ("current", "velocity"), "current_variation": ("current", "variation"),
    "max_tau": ("limit", "max_tau"), "tau_smoothing": ("limit", "smoothing"),
    "tau_time_constant": ("lag", "time_constant"), "tau_rate_limit": ("lag", "rate_limit"),
}  # fmt: skip
_SETTING_OF = {part: key for key, part in _PARTS.items()}
_WHOLE = ("waves", "wind", "noise", "thrusters")
_MAIN_PART = ("dm_scale", "ds_scale", "current", "max_tau", "tau_time_constant")
# the argument of disturbance() that makes each built-in element
_ARGUMENT = {"d_m": "dm", "d_s": "ds", "waves": "waves", "wind": "wind", "current": "current",
             "lag": "time_constant", "noise": "noise", "thrusters": "thrusters",
             "limit": "max_tau"}  # fmt: skip


class _Fields(NamedTuple):
    elements: tuple = ()


class DisturbanceParams(_Fields):
    """The rollout's elements (module docstring).

    Attributes:
        elements: every element, in the layout of the module docstring.

    Read by name (None where absent): ``dm_scale``
    (:class:`~usvjax.elements.disturbances.ModellingUncertainty`'s scale: None means no
    d_m at all, as in path following, which has no tracking error), ``ds_scale`` and
    ``ds_phase`` (:class:`~usvjax.elements.disturbances.EnvironmentalForce`), ``waves``
    (:class:`~usvjax.elements.waves.WaveParams`), ``wind``
    (:class:`~usvjax.elements.wind.WindParams`), ``noise``
    (:class:`~usvjax.elements.sensors.SensorNoise`), ``thrusters``
    (:class:`~usvjax.elements.allocation.Thrusters`); ``current`` (the (3,) mean
    earth-frame current [m/s]) and ``current_variation``
    (:class:`~usvjax.elements.current.Current`); ``max_tau`` and ``tau_smoothing``
    (:class:`~usvjax.elements.actuators.ForceLimit`); ``tau_time_constant`` and
    ``tau_rate_limit`` (:class:`~usvjax.elements.actuators.ThrusterLag`); ``registered``,
    the elements that are not built in.
    """

    __slots__ = ()

    def element(self, name: str):
        """The built-in element ``name`` (a key of :data:`BUILT_IN_ELEMENTS`), or None."""
        kind = BUILT_IN_ELEMENTS[name]
        return next((el for el in self.elements if type(el) is kind), None)

    @property
    def registered(self) -> tuple:
        """The elements that are not built in, in their order."""
        return tuple(el for el in self.elements if type(el) not in _NAME_OF)

    def __getattr__(self, name):
        # only reached for names that are not fields: the built-in elements' views
        if name in _WHOLE:
            return self.element(name)
        if name in _PARTS:
            owner, field = _PARTS[name]
            el = self.element(owner)
            return None if el is None else getattr(el, field)
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def check_finite(self, prefix: str = "disturbance.") -> None:
        """A ``ValueError`` for a number that is not finite in any element, naming it
        as the settings are named (``disturbance.ds_scale``, ``disturbance.waves.omega``;
        a registered element by its type).

        Args:
            prefix: what the names start with.
        """
        for el in self.elements:
            name = _NAME_OF.get(type(el))
            if name is None:
                check_fields_finite(el, f"{prefix}{type(el).__name__}.")
                continue
            for field, value in el._asdict().items():
                key = _SETTING_OF.get((name, field))
                where = f"{prefix}{key}" if key else f"{prefix}{name}.{field}"
                if hasattr(value, "_asdict"):
                    check_fields_finite(value, f"{where}.")
                elif value is not None and not isinstance(value, tuple):
                    check_finite(value, where)

    def _replace(self, **changes) -> DisturbanceParams:
        """A copy with fields, built-in elements or their settings replaced (by the names
        of :func:`disturbance`'s arguments; None removes an element or a setting)."""
        fields = {k: changes.pop(k) for k in _Fields._fields if k in changes}
        out = _Fields._replace(self, **fields) if fields else self
        if not changes:
            return out
        built = {name: out.element(name) for name in BUILT_IN_ELEMENTS}
        # an element's main setting first: the others are settings of that element
        for key in sorted(changes, key=lambda k: k not in _MAIN_PART):
            value = changes[key]
            if key in _WHOLE:
                if value is not None and type(value) is not BUILT_IN_ELEMENTS[key]:
                    raise ValueError(f"{key} must be a {BUILT_IN_ELEMENTS[key].__name__}, "
                                     f"got {type(value).__name__}")  # fmt: skip
                built[key] = value
                continue
            if key not in _PARTS:
                raise ValueError(f"unknown disturbance setting {key!r}")
            owner, field = _PARTS[key]
            el = built[owner]
            if key in _MAIN_PART:
                built[owner] = (None if value is None else _new(owner, value)
                                if el is None else el._replace(**{field: value}))  # fmt: skip
            elif el is not None:
                built[owner] = el._replace(**{field: value})
            elif value is not None:
                main = next(k for k in _MAIN_PART if _PARTS[k][0] == owner)
                raise ValueError(f"{key} needs {main}")
        return _Fields._replace(out, elements=layout(built, out.registered))


def _new(name: str, main):
    """The built-in element ``name`` made from its main setting alone."""
    if name == "d_s":  # the paper's phases
        return EnvironmentalForce(main, jnp.zeros((3, 2), jnp.asarray(main).dtype))
    return BUILT_IN_ELEMENTS[name](main)


def layout(built: dict, registered: tuple) -> tuple:
    """The elements tuple of the built-in elements ``built`` (name -> element or None)
    and the ``registered`` ones, in the module docstring's layout."""
    out = []
    for name in _LAYOUT:
        if name is None:
            out.extend(registered)
        elif built.get(name) is not None:
            out.append(built[name])
    return tuple(out)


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
        elements: registered elements (:mod:`usvjax.elements`) of any role, e.g. a
            :class:`~usvjax.elements.wave_drift.WaveDrift` (which needs ``waves``).

    Returns:
        The :class:`DisturbanceParams`, the built-in elements and ``elements`` in one
        tuple (the module docstring's layout).

    >>> from usvjax import disturbance
    >>> disturbance(dm=False).dm_scale.tolist()
    [0.0, 0.0, 0.0]
    >>> [type(el).__name__ for el in disturbance(current=(0.2, 0.0), max_tau=5.0).elements]
    ['ModellingUncertainty', 'EnvironmentalForce', 'Current', 'ForceLimit']
    """
    dm_scale = broadcast3(float(dm) if isinstance(dm, bool) else dm, "dm (d_m scale)")
    ds_scale = broadcast3(float(ds) if isinstance(ds, bool) else ds, "ds (d_s scale)")
    phase = np.zeros((3, 2)) if ds_phase is None else as_float_array(ds_phase, "ds_phase")
    if phase.shape != (3, 2):
        raise ValueError(f"ds_phase must have shape (3, 2), got {phase.shape}")
    built = {"d_m": ModellingUncertainty(jnp.asarray(dm_scale)),
             "d_s": EnvironmentalForce(jnp.asarray(ds_scale), jnp.asarray(phase))}  # fmt: skip
    if current is not None:
        if not isinstance(current, (tuple, list)) or len(current) != 2:
            raise ValueError(f"current must be (speed, direction [rad]), got {current!r}")
        speed = real(current[0], "current speed", nonnegative=True)
        direction = real(current[1], "current direction")
        if current_variation is not None:
            _check_type(current_variation, CurrentVariation, "current_variation")
            check_fields_finite(current_variation, "current_variation.")
        built["current"] = Current(jnp.asarray(current_velocity(speed, direction)),
                                   current_variation)  # fmt: skip
    elif current_variation is not None:
        raise ValueError("current_variation needs current (the mean it varies about)")
    if max_tau is not None:
        limit = _positive3(max_tau, "max_tau")
        smoothing = None
        if tau_smoothing is not None:
            smoothing = limit * real(tau_smoothing, "tau_smoothing", positive=True, maximum=1.0)
        built["limit"] = ForceLimit(limit, smoothing)
    elif tau_smoothing is not None:
        raise ValueError("tau_smoothing needs max_tau (it smooths the clip there)")
    if time_constant is not None:
        rate = None if rate_limit is None else _positive3(rate_limit, "rate_limit")
        built["lag"] = ThrusterLag(_positive3(time_constant, "time_constant"), rate)
    elif rate_limit is not None:
        raise ValueError("rate_limit needs time_constant (it bounds the thrusters' lag)")
    for name, value, kind, check in (("waves", waves, WaveParams, True),
                                     ("wind", wind, WindParams, True),
                                     ("thrusters", thrusters, Thrusters, False),
                                     ("noise", noise, SensorNoise, False)):  # fmt: skip
        if value is not None:
            _check_type(value, kind, name)
            if check:
                check_fields_finite(value, f"{name}.")
            built[name] = value
    registered = ()
    if elements:
        from usvjax.elements.base import check_elements

        registered = check_elements(elements)
        for el in registered:
            if type(el) in _NAME_OF:
                raise ValueError(f"{type(el).__name__} is built in: pass it as "
                                 f"{_ARGUMENT[_NAME_OF[type(el)]]}=, not in elements")  # fmt: skip
            check_fields_finite(el, f"{type(el).__name__}.")
    params = DisturbanceParams(layout(built, registered))
    for el in registered:
        for field in getattr(el, "needs", ()):
            if getattr(params, field) is None:
                raise ValueError(f"{type(el).__name__} needs {field}")
    return params


def _check_type(value, kind, name: str) -> None:
    if not isinstance(value, kind):
        raise ValueError(f"{name} must be a {kind.__name__}, got {type(value).__name__}")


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
