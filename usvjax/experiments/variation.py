"""A seeded variation model: batches of "true" plants while the controllers keep the model.

Sample ``i`` of a sweep with seed ``s`` draws from ``jax.random.fold_in(PRNGKey(s), i)``,
so every sample is reproducible from (seed, index) alone, whatever the chunking,
sharding or number of processes.

Per sample (docs/design.md section 3, "unknown parts" Delta M', Delta C', Delta D'):

- every coefficient of :data:`PERTURBED_FIELDS` (m, Iz, xg, the added masses, the linear
  damping and, with ``nonlinear_damping``, the nonlinear damping; an MMG ship's
  :data:`MMG_FIELDS`) is multiplied by ``1 + delta`` with ``delta ~ U(-r, r)`` or ``r *
  N(0, 1)`` truncated at +-2 sigma;
  the factor is floored at 0.05 so a mass never turns negative. A coefficient that is
  zero in the nominal vessel stays zero (a relative perturbation of nothing);
- d_s (47): per-axis amplitude scale ``ds_scale * (1 + delta)`` and, unless the variation is zero,
  random phases ``U(-pi, pi)`` on both harmonics of every axis;
- d_m (44)-(46): on or off, per-axis scale ``dm_scale * (1 + delta)``;
- initial pose and velocity offsets ``U(-a, a)`` per component (default zero);
- with ``sea``, the sea state, current and sensor noise (:mod:`usvjax.elements.sea_variation`).

Fields the model does not draw (actuator limits, thrusters, thruster lag) come from a
``fixed`` :class:`~usvjax.elements.plant.DisturbanceParams`, the same for every sample.
"""

from __future__ import annotations

import functools
from dataclasses import asdict, dataclass, field
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from usvjax.elements.plant import DisturbanceParams, disturbance
from usvjax.elements.sea_variation import SeaStructure, SeaVariation, sea_sample, sea_split
from usvjax.validation import real
from usvjax.validation import seed as check_seed
from usvjax.vessels.hull import NONLINEAR_DAMPING, VesselParams, with_nonlinear_damping

__all__ = ["VariationSpec", "Samples", "sample", "PERTURBED_FIELDS", "MMG_FIELDS",
           "varied_fields"]  # fmt: skip

LINEAR_FIELDS = (
    "m", "Iz", "xg", "X_udot", "Y_vdot", "Y_rdot", "N_vdot", "N_rdot",
    "X_u", "Y_v", "Y_r", "N_v", "N_r",
)  # fmt: skip
PERTURBED_FIELDS = LINEAR_FIELDS + tuple(NONLINEAR_DAMPING)
#: An MMG ship's (:class:`~usvjax.vessels.mmg.MMGShip`) varied coefficients: its mass,
#: inertia and added masses and its hull's; its propeller's and rudder's are the
#: element's (:mod:`usvjax.elements.propeller_rudder`), taken from the nominal ship.
MMG_FIELDS = (
    "m", "I_zG", "m_x", "m_y", "J_z", "R_0", "X_vv", "X_vr", "X_rr", "X_vvvv",
    "Y_v", "Y_r", "Y_vvv", "Y_vvr", "Y_vrr", "Y_rrr", "N_v", "N_r", "N_vvv", "N_vvr",
    "N_vrr", "N_rrr",
)  # fmt: skip


def varied_fields(nominal) -> tuple[str, ...]:
    """The coefficients a sample draws for the vessel type of ``nominal``: every one of
    :data:`PERTURBED_FIELDS` (of which the spec's ``nonlinear_damping`` picks), or
    :data:`MMG_FIELDS` for an MMG ship.

    Args:
        nominal: the nominal vessel.
    """
    return PERTURBED_FIELDS if isinstance(nominal, VesselParams) else MMG_FIELDS


@dataclass(frozen=True)
class VariationSpec:
    """How the true plant, disturbances and initial state vary around the nominal.

    Attributes:
        relative: default relative spread r in [0, 1) for every coefficient and scale.
        distribution: ``"uniform"`` (U(-r, r)) or ``"normal"`` (r N(0,1), +-2 sigma).
        per_coefficient: overrides of r for named fields, e.g. ``{"m": 0.05}``.
        nonlinear_damping: give the true plant the 2004 nonlinear damping (perturbed too).
        ds_scale: nominal d_s amplitude multiplier (2.0 doubles the disturbance).
        ds_scale_spread: relative spread of the d_s amplitude scales (default r).
        random_phase: random d_s phases (default: whenever r > 0).
        dm: d_m on or off; dm_scale: its nominal scale; dm_scale_spread: its spread (r).
        eta0_offset, eta_dot0_offset: half-widths of uniform initial-state offsets.
        sea: None, or the sea states, current and noise the samples meet
            (:class:`~usvjax.elements.sea_variation.SeaVariation`).
    """

    relative: float = 0.2
    distribution: str = "uniform"
    per_coefficient: dict = field(default_factory=dict)
    nonlinear_damping: bool = False
    ds_scale: float = 1.0
    ds_scale_spread: float | None = None
    random_phase: bool | None = None
    dm: bool = True
    dm_scale: float = 1.0
    dm_scale_spread: float | None = None
    eta0_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    eta_dot0_offset: tuple[float, float, float] = (0.0, 0.0, 0.0)
    sea: SeaVariation | None = None

    def __post_init__(self):
        def spread(value, name):
            value = real(value, name, nonnegative=True)
            if not value < 1:
                raise ValueError(f"{name} must be in [0, 1), got {value!r}")

        spread(self.relative, "variation (relative spread)")
        if self.distribution not in ("uniform", "normal"):
            raise ValueError(
                f"distribution must be 'uniform' or 'normal', got {self.distribution!r}"
            )
        if not isinstance(self.per_coefficient, dict):
            raise ValueError(f"per_coefficient must be a dict, got {self.per_coefficient!r}")
        unknown = set(self.per_coefficient) - set(PERTURBED_FIELDS) - set(MMG_FIELDS)
        if unknown:
            raise ValueError(
                f"unknown coefficient(s) {sorted(unknown)}; perturbable: {list(PERTURBED_FIELDS)}"
                f" (an MMG ship's: {list(MMG_FIELDS)})"
            )
        for name, value in self.per_coefficient.items():
            spread(value, f"spread of {name}")
        for name in ("nonlinear_damping", "dm"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"{name} must be True or False, got {getattr(self, name)!r}")
        if self.random_phase is not None and not isinstance(self.random_phase, bool):
            raise ValueError(f"random_phase must be True, False or None, got {self.random_phase!r}")
        real(self.ds_scale, "ds_scale (d_s amplitude scale)", nonnegative=True)
        real(self.dm_scale, "dm_scale (d_m scale)", nonnegative=True)
        for name in ("ds_scale_spread", "dm_scale_spread"):
            if getattr(self, name) is not None:
                spread(getattr(self, name), name)
        for name in ("eta0_offset", "eta_dot0_offset"):
            value = getattr(self, name)
            if not isinstance(value, (tuple, list)) or len(value) != 3:
                raise ValueError(f"{name} must be three non-negative numbers, got {value!r}")
            for v in value:
                real(v, name, nonnegative=True)
        if self.sea is not None and not isinstance(self.sea, SeaVariation):
            raise ValueError(f"sea must be a SeaVariation or None, got {self.sea!r}")

    def to_dict(self) -> dict:
        return asdict(self)


class Samples(NamedTuple):
    """A batch of sampled scenarios (leading axis = sample)."""

    index: jnp.ndarray
    plant: VesselParams
    dist: DisturbanceParams
    eta0: jnp.ndarray
    eta_dot0: jnp.ndarray


class _Structure(NamedTuple):
    """What of a :class:`VariationSpec` the sampling program's shape depends on (its
    numbers are :func:`_split`'s values)."""

    distribution: str
    nonlinear_damping: bool
    random_phase: bool | None  # None: where the relative spread is positive
    dm: bool
    sea: SeaStructure | None


def _split(spec: VariationSpec) -> tuple[_Structure, dict]:
    """``(structure, values)`` of ``spec``: the static part, and its numbers as host
    arrays (every spread resolved), the arguments of one program per structure."""
    structure = _Structure(spec.distribution, spec.nonlinear_damping, spec.random_phase,
                           spec.dm, None)  # fmt: skip
    sea = None
    if spec.sea is not None:
        sea_structure, sea = sea_split(spec.sea)
        structure = structure._replace(sea=sea_structure)
    r = float(spec.relative)
    values = {
        "relative": np.float64(r),
        "spread": {
            name: np.float64(spec.per_coefficient.get(name, r))
            for name in PERTURBED_FIELDS + MMG_FIELDS
        },
        "ds_scale": np.float64(spec.ds_scale),
        "ds_spread": np.float64(r if spec.ds_scale_spread is None else spec.ds_scale_spread),
        "dm_scale": np.float64(spec.dm_scale),
        "dm_spread": np.float64(r if spec.dm_scale_spread is None else spec.dm_scale_spread),
        "eta0_offset": np.asarray(spec.eta0_offset, dtype=float),
        "eta_dot0_offset": np.asarray(spec.eta_dot0_offset, dtype=float),
        "sea": sea,
    }
    return structure, values


def _relative_draw(key, spread, distribution, shape=()):
    if distribution == "uniform":
        delta = jax.random.uniform(key, shape, minval=-1.0, maxval=1.0)
    else:
        delta = jax.random.truncated_normal(key, -2.0, 2.0, shape)
    return jnp.maximum(1.0 + spread * delta, 0.05)


def _one_sample(structure: _Structure, values, nominal, eta0, eta_dot0, base, index, key,
                sea_key):  # fmt: skip
    names = varied_fields(nominal)
    keys = jax.random.split(key, len(names) + 6)
    plant = with_nonlinear_damping(nominal) if structure.nonlinear_damping else nominal
    fields = PERTURBED_FIELDS if structure.nonlinear_damping else LINEAR_FIELDS
    fields = fields if isinstance(nominal, VesselParams) else names
    distribution = structure.distribution
    updates = {}
    for k, name in zip(keys, names, strict=False):
        if name not in fields:
            continue
        draw = _relative_draw(k, values["spread"][name], distribution)
        updates[name] = getattr(plant, name) * draw
    plant = plant._replace(**updates)
    k_ds, k_phase, k_dm, k_eta, k_etad = keys[len(names) : len(names) + 5]
    ds_scale = values["ds_scale"] * _relative_draw(k_ds, values["ds_spread"], distribution, (3,))
    phase = jax.random.uniform(k_phase, (3, 2), minval=-jnp.pi, maxval=jnp.pi)
    if structure.random_phase is None:  # the default: random phases with any spread
        phase = jnp.where(values["relative"] > 0, phase, 0.0)
    elif not structure.random_phase:
        phase = jnp.zeros((3, 2))
    dm_scale = (
        values["dm_scale"] * _relative_draw(k_dm, values["dm_spread"], distribution, (3,))
        if structure.dm
        else jnp.zeros(3)
    )
    off_eta = values["eta0_offset"] * jax.random.uniform(k_eta, (3,), minval=-1, maxval=1)
    off_etad = values["eta_dot0_offset"] * jax.random.uniform(k_etad, (3,), minval=-1, maxval=1)
    dist = base._replace(dm_scale=dm_scale, ds_scale=ds_scale, ds_phase=phase)
    if structure.sea is not None:
        # the last key, unused before the sea existed: the other draws stay as they were
        sea = sea_sample(structure.sea, values["sea"], index, keys[-1], plant.m, sea_key)
        dist = dist._replace(**sea)
    return plant, dist, eta0 + off_eta, eta_dot0 + off_etad


@functools.partial(jax.jit, static_argnums=0)
def _draw(structure: _Structure, values, nominal, eta0, eta_dot0, seed, indices, fixed):
    """:func:`sample` as one program per structure: the spec's numbers, the vessel, the
    initial state, the seed and the indices are its arguments."""
    indices = jnp.asarray(indices, dtype=jnp.int32)
    base = jax.random.PRNGKey(seed)
    keys = jax.vmap(lambda i: jax.random.fold_in(base, i))(indices)
    eta0 = jnp.asarray(eta0, dtype=float)
    eta_dot0 = jnp.asarray(eta_dot0, dtype=float)
    # the sea states' frequencies: a key no sample index reaches (indices < 2^31 - 1)
    sea_key = jax.random.fold_in(base, 2**31 - 1)

    def one(i, k):
        return _one_sample(structure, values, nominal, eta0, eta_dot0, fixed, i, k, sea_key)

    plant, dist, e0, ed0 = jax.vmap(one)(indices, keys)
    return Samples(indices, plant, dist, e0, ed0)


def _host(x):
    # a list or a number becomes a NumPy array here: in the program, a list would be a
    # tree of scalars, and jnp.asarray of one a program of its own
    return x if isinstance(x, (jax.Array, np.ndarray)) else np.asarray(x)


def sample(
    spec: VariationSpec,
    nominal: VesselParams,
    eta0: ArrayLike,
    eta_dot0: ArrayLike,
    seed: int,
    indices: ArrayLike,
    fixed: DisturbanceParams | None = None,
) -> Samples:
    """Draw the samples ``indices`` (1-D int array) of the sweep with ``seed``.

    One compiled program per structure of the spec (its distribution, which parts vary
    and are present), the vessel's type and the number of indices: another spread,
    scale, offset, sea state, vessel, initial state or seed compiles nothing.

    Args:
        spec: the variation model.
        nominal: the nominal vessel the plants vary around.
        eta0, eta_dot0: the nominal initial state.
        seed: the sweep's seed, in [0, 2^31 - 1].
        indices: which samples to draw (any subset gives the same members).
        fixed: the fields the model does not draw (actuators), shared by every sample;
            its dm_scale, ds_scale and ds_phase are ignored (None: no actuator model).

    >>> import jax.numpy as jnp, usvjax
    >>> from usvjax.experiments.variation import VariationSpec, sample
    >>> s = sample(VariationSpec(0.2), usvjax.cybership2(), *usvjax.initial_state("SET1"),
    ...            seed=0, indices=jnp.arange(4))
    >>> s.plant.m.shape
    (4,)
    """
    if fixed is None:
        fixed = disturbance(dm=0.0, ds=0.0)
    elif not isinstance(fixed, DisturbanceParams):
        raise ValueError(f"fixed must be a DisturbanceParams or None, got {fixed!r}")
    structure, values = _split(spec)
    # a number is checked and goes in as the int32 the key takes; a JAX array as it is
    seed = seed if isinstance(seed, jax.Array) else np.int32(check_seed(seed))
    return _draw(structure, values, nominal, _host(eta0), _host(eta_dot0), seed,
                 _host(indices), fixed)  # fmt: skip
