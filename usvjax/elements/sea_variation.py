"""The sea in the variation model: sea states, wave and current directions, current speeds
and sensor-noise levels drawn per sample (:mod:`usvjax.experiments.variation`).

Sample ``i`` of a sweep gets, from its own key (so again reproducible from (seed, i)):

- sea state ``j = i mod K`` of the K given ``(H_s, T_p)`` pairs: stratified, so that each
  sea state holds ``n / K`` samples (to one) and the summary per sea state compares
  equal groups. Each sea state has one set of frequencies (drawn in their bins,
  :func:`usvjax.elements.waves.frequency_grid`, from the seed and the state alone); each sample
  its own phases, on its own hull mass, travelling towards ``wave_direction_deg`` or, if
  that is None, a direction uniform in [0, 360) deg: the random-phase model, every sample
  an independent realisation of its sea state. A sample's waves hold the components of
  all K sea states, zero but its own: every sample of a sweep then has the same
  frequencies, whose sines and cosines the batch computes once per stage
  (:func:`usvjax.simulation.batching.shared_wave_frequencies`), for K n multiply-adds per sample;
- a constant current (:mod:`usvjax.elements.current`) of speed ``U(lo, hi)`` flowing towards
  ``current_direction_deg`` or a uniform direction;
- sensor noise (:mod:`usvjax.elements.sensors`) of standard deviations ``level * eta_std`` and
  ``level * eta_dot_std`` with ``level ~ U(lo, hi)``, on the sample's own noise key.

Each part is present in every sample or in none (the rollouts of a chunk share one
program): waves when ``sea_states`` is non-empty, a current when its upper speed is
positive, noise when a standard deviation is.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.elements.current import current_velocity
from usvjax.elements.sensors import SensorNoise
from usvjax.elements.waves import check_sea, components, frequency_grid
from usvjax.validation import integer, real

__all__ = ["SeaVariation", "SeaStructure", "sea_split", "sea_sample", "sea_state_of"]

#: At most this many sea states: a sample carries K n components (memory and
#: multiply-adds grow with K), and the summary prints one row per sea state.
MAX_SEA_STATES = 16


def _range(value, name: str) -> tuple[float, float]:
    """``(lo, hi)`` of one number (a fixed value) or two, both >= 0 and lo <= hi."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value, value)
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f"{name} must be one number or [lo, hi], got {value!r}")
    lo, hi = (real(v, name, nonnegative=True) for v in value)
    if lo > hi:
        raise ValueError(f"{name} must have lo <= hi, got {list(value)!r}")
    return lo, hi


def _direction(value, name: str) -> float | None:
    return None if value is None else real(value, name)


def _triple(value, name: str) -> tuple[float, float, float]:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value,) * 3
    if not isinstance(value, (tuple, list)) or len(value) != 3:
        raise ValueError(f"{name} must be one number or three, got {value!r}")
    return tuple(real(v, name, nonnegative=True) for v in value)


@dataclass(frozen=True)
class SeaVariation:
    """Which sea the samples of a sweep or a tuning batch meet (module docstring).

    Attributes:
        sea_states: ``((H_s [m], T_p [s]), ...)``: sample i meets sea state ``i mod K``
            (empty: no waves).
        wave_direction_deg: where the waves travel towards [deg]; None: uniform.
        wave_components: components of each realisation (:func:`usvjax.elements.waves.realise`).
        gamma: the JONSWAP peak enhancement (>= 1).
        current_speed: V_c [m/s], one number or ``[lo, hi]`` drawn uniformly (0: none).
        current_direction_deg: where the water flows towards [deg]; None: uniform.
        eta_std, eta_dot_std: the noise's standard deviations at level 1 (one number or
            three) [m, m, rad] and [m/s, m/s, rad/s] (0: no noise).
        noise_level: the multiplier of both, one number or ``[lo, hi]`` drawn uniformly.
    """

    sea_states: tuple = ()
    wave_direction_deg: float | None = None
    wave_components: int = 100
    gamma: float = 3.3
    current_speed: float | tuple = 0.0
    current_direction_deg: float | None = None
    eta_std: float | tuple = 0.0
    eta_dot_std: float | tuple = 0.0
    noise_level: float | tuple = 1.0

    def __post_init__(self):
        states = self.sea_states
        if not isinstance(states, (tuple, list)) or len(states) > MAX_SEA_STATES:
            raise ValueError(
                f"sea_states must be a list of at most {MAX_SEA_STATES} (hs, tp) pairs, "
                f"got {states!r}"
            )
        pairs = []
        for pair in states:
            if not isinstance(pair, (tuple, list)) or len(pair) != 2:
                raise ValueError(f"a sea state must be (hs, tp), got {pair!r}")
            hs, tp = real(pair[0], "sea state hs"), real(pair[1], "sea state tp")
            check_sea(hs, tp, 3.3, 1, "sea state ")
            pairs.append((hs, tp))
        # canonical forms, so that equal seas compare (and record) equal
        object.__setattr__(self, "sea_states", tuple(pairs))
        object.__setattr__(
            self, "wave_direction_deg", _direction(self.wave_direction_deg, "wave_direction_deg")
        )
        integer(self.wave_components, "wave_components", minimum=1, maximum=10_000)
        check_sea(0.0, 1.0, real(self.gamma, "gamma (peak enhancement)"), 1)
        object.__setattr__(self, "current_speed", _range(self.current_speed, "current_speed"))
        object.__setattr__(
            self,
            "current_direction_deg",
            _direction(self.current_direction_deg, "current_direction_deg"),
        )
        object.__setattr__(self, "eta_std", _triple(self.eta_std, "eta_std"))
        object.__setattr__(self, "eta_dot_std", _triple(self.eta_dot_std, "eta_dot_std"))
        object.__setattr__(self, "noise_level", _range(self.noise_level, "noise_level"))

    @property
    def n_states(self) -> int:
        return len(self.sea_states)

    @property
    def has_waves(self) -> bool:
        return bool(self.sea_states)

    @property
    def has_current(self) -> bool:
        return self.current_speed[1] > 0

    @property
    def has_noise(self) -> bool:
        return any(self.eta_std) or any(self.eta_dot_std)

    def to_dict(self) -> dict:
        return asdict(self)


def sea_state_of(sea: SeaVariation | SeaStructure | None, index):
    """The sea state of sample ``index`` (``index mod K``), or -1 without sea states.

    Args:
        sea: the sea's variation, or its structure (:func:`sea_split`; None: none).
        index: sample indices (an int or an integer array).
    """
    if sea is None or not sea.n_states:
        return jnp.full_like(jnp.asarray(index), -1)
    return jnp.asarray(index) % sea.n_states


class SeaStructure(NamedTuple):
    """What of a :class:`SeaVariation` the sampling program's shape depends on (its
    numbers are :func:`sea_split`'s values): the sea-state and component counts, which
    parts are present, and which directions are drawn."""

    n_states: int
    wave_components: int
    random_wave_direction: bool
    current: bool
    random_current_direction: bool
    noise: bool


def sea_split(sea: SeaVariation) -> tuple[SeaStructure, dict]:
    """``(structure, values)`` of ``sea``: the static part and the numbers (host arrays),
    so that another H_s, T_p, direction, speed or noise level draws with the same program.

    Args:
        sea: the sea's variation.
    """
    structure = SeaStructure(
        len(sea.sea_states), sea.wave_components, sea.wave_direction_deg is None,
        sea.has_current, sea.current_direction_deg is None, sea.has_noise,
    )  # fmt: skip
    pairs = np.asarray(sea.sea_states, dtype=float).reshape(-1, 2)
    values = {
        "hs": pairs[:, 0],
        "tp": pairs[:, 1],
        "gamma": np.float64(sea.gamma),
        "wave_direction_deg": np.float64(sea.wave_direction_deg or 0.0),
        "current_speed": np.asarray(sea.current_speed, dtype=float),
        "current_direction_deg": np.float64(sea.current_direction_deg or 0.0),
        "eta_std": np.asarray(sea.eta_std, dtype=float),
        "eta_dot_std": np.asarray(sea.eta_dot_std, dtype=float),
        "noise_level": np.asarray(sea.noise_level, dtype=float),
    }
    return structure, values


def _uniform(key, lo_hi):
    lo, hi = lo_hi[0], lo_hi[1]
    return lo + (hi - lo) * jax.random.uniform(key)


def _direction_draw(key, random: bool, degrees):
    if random:
        return jax.random.uniform(key, maxval=2 * jnp.pi)
    return jnp.deg2rad(degrees)


def _union_waves(structure: SeaStructure, values, state, key, sea_key, mass, along):
    """The sample's waves over every sea state's components, zero but those of ``state``."""
    n = structure.wave_components
    phases = jax.random.uniform(key, (structure.n_states, n), maxval=2 * jnp.pi)
    parts = []
    for k in range(structure.n_states):
        hs, tp = values["hs"][k], values["tp"][k]
        omega, dw = frequency_grid(jax.random.fold_in(sea_key, k), tp, n)
        # H_s = 0 off the sample's own sea state: amplitudes and forces exactly zero
        own = jnp.where(state == k, hs, 0.0)
        parts.append(components(omega, dw, phases[k], own, tp, along, mass, values["gamma"]))
    return parts[0]._replace(**{
        f: jnp.concatenate([getattr(p, f) for p in parts])
        for f in ("omega", "amplitude", "cos_phase", "sin_phase", "force")
    })  # fmt: skip


def sea_sample(structure: SeaStructure, values: dict, index, key, mass, sea_key) -> dict:
    """The disturbance fields of one sample (``waves``, ``current``, ``noise``; those the
    sea leaves out are absent).

    Args:
        structure, values: the sea's variation (:func:`sea_split`; the values may be traced).
        index: the sample's index (traced).
        key: the sample's sea key.
        mass: the sample's true hull mass [kg] (the waves' load scales with it).
        sea_key: the sweep's key of the sea states' frequencies (the same for every
            sample).
    """
    k_waves, k_wdir, k_speed, k_cdir, k_level, k_noise = jax.random.split(key, 6)
    fields = {}
    if structure.n_states:
        beta = _direction_draw(k_wdir, structure.random_wave_direction,
                               values["wave_direction_deg"])  # fmt: skip
        along = jnp.stack([jnp.cos(beta), jnp.sin(beta)])
        state = sea_state_of(structure, index)
        fields["waves"] = _union_waves(structure, values, state, k_waves, sea_key, mass, along)
    if structure.current:
        speed = _uniform(k_speed, values["current_speed"])
        beta = _direction_draw(k_cdir, structure.random_current_direction,
                               values["current_direction_deg"])  # fmt: skip
        fields["current"] = jnp.stack(list(current_velocity(speed, beta)))
    if structure.noise:
        level = _uniform(k_level, values["noise_level"])
        fields["noise"] = SensorNoise(k_noise, level * values["eta_std"],
                                      level * values["eta_dot_std"])  # fmt: skip
    return fields
