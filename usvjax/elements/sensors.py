"""Sensor noise: seeded Gaussian noise on the measured pose and velocity.

The controller sees ``eta + n_eta`` and ``eta_dot + n_eta_dot`` (so ``e + n_eta`` and
``e_dot + n_eta_dot``), the plant and the metrics the true state. Each component is
``std_j * N(0, 1)``, drawn afresh for every period of the grid (every RK4 step in
continuous mode, every sample in sampled mode) and held through it: a rollout is
reproducible from its key, and a batch of rollouts with per-rollout keys has
independent noise.

Why not ``jax.random.normal(fold_in(key, k))``: threefry costs per rollout and step
about as much as C4's whole closed-loop step, and halved the throughput of a batch with
per-rollout keys. The draws here are a counter-based integer hash (Wellons' "lowbias32"
finaliser, twice) of the key and the counter ``6 k + j``, mapped to a uniform and then
through the inverse error function: ten integer operations per value. It is a
simulation generator, not a cryptographic one; the tests check the means, standard
deviations and the correlations between periods, components and keys.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import jax.scipy.special

from usvjax.validation import broadcast3, real
from usvjax.validation import seed as check_seed
from usvjax.vec3 import Vec3

__all__ = ["SensorNoise", "sensor_noise", "noise_sample"]


class SensorNoise(NamedTuple):
    """The noise of one rollout.

    Attributes:
        key: the PRNG key (``jax.random.PRNGKey(seed)``, uint32 (2,)).
        eta_std: (3,) standard deviations of the measured pose [m, m, rad].
        eta_dot_std: (3,) those of the measured earth-frame velocity [m/s, m/s, rad/s].
    """

    key: jnp.ndarray
    eta_std: jnp.ndarray
    eta_dot_std: jnp.ndarray

    def sample(self, k) -> tuple[Vec3, Vec3]:
        """A measurement element: the noise ``(n_eta, n_eta_dot)`` of period ``k``."""
        return noise_sample(self, k)


def sensor_noise(eta_std=0.0, eta_dot_std=0.0, seed: int = 0) -> SensorNoise:
    """Validated sensor noise (module docstring).

    Args:
        eta_std: one number or three, >= 0.
        eta_dot_std: one number or three, >= 0.
        seed: the noise's seed, in [0, 2^31 - 1].
    """
    stds = []
    for name, value in (("eta_std", eta_std), ("eta_dot_std", eta_dot_std)):
        values = broadcast3(value, name)
        for v in values:
            real(float(v), name, nonnegative=True)
        stds.append(jnp.asarray(values, dtype=float))
    return SensorNoise(jax.random.PRNGKey(check_seed(seed)), *stds)


def _mix(x):
    """Wellons' lowbias32 integer finaliser (uint32 in, uint32 out)."""
    x = x ^ (x >> 16)
    x = x * jnp.uint32(0x7FEB352D)
    x = x ^ (x >> 15)
    x = x * jnp.uint32(0x846CA68B)
    return x ^ (x >> 16)


def noise_sample(noise: SensorNoise, k) -> tuple[Vec3, Vec3]:
    """``(n_eta, n_eta_dot)`` of period ``k`` (module docstring).

    Args:
        noise: the rollout's noise.
        k: the period's index (an integer scalar, traced in the scan).
    """
    key = jnp.asarray(noise.key, dtype=jnp.uint32)
    counter = jnp.asarray(k, dtype=jnp.uint32) * jnp.uint32(6) + jnp.arange(6, dtype=jnp.uint32)
    bits = _mix(_mix(counter ^ key[0]) + key[1])
    dtype = noise.eta_std.dtype
    # the top 24 bits, centred in their bin: a uniform in (-1, 1), never +-1
    u = ((bits >> 8).astype(dtype) + 0.5) * (2.0 / 2**24) - 1.0
    z = jnp.sqrt(jnp.asarray(2.0, dtype)) * jax.scipy.special.erfinv(u)
    n_eta, n_eta_dot = z[:3] * noise.eta_std, z[3:] * noise.eta_dot_std
    return Vec3(*(n_eta[i] for i in range(3))), Vec3(*(n_eta_dot[i] for i in range(3)))
