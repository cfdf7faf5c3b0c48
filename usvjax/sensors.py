"""Sensor noise: seeded Gaussian noise on the measured pose and velocity.

The controller sees ``eta + n_eta`` and ``eta_dot + n_eta_dot`` (so ``e + n_eta`` and
``e_dot + n_eta_dot``), the plant and the metrics the true state. Each component is
``std_j * N(0, 1)``, drawn afresh for every period of the grid (every RK4 step in
continuous mode, every sample in sampled mode) and held through it, from
``fold_in(key, k)`` for period ``k``: a rollout is reproducible from its key, and a batch
of rollouts with per-rollout keys has independent noise.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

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


def noise_sample(noise: SensorNoise, k) -> tuple[Vec3, Vec3]:
    """``(n_eta, n_eta_dot)`` of period ``k``.

    Args:
        noise: the rollout's noise.
        k: the period's index (an integer scalar, traced in the scan).
    """
    z = jax.random.normal(jax.random.fold_in(noise.key, k), (6,), dtype=noise.eta_std.dtype)
    n_eta, n_eta_dot = z[:3] * noise.eta_std, z[3:] * noise.eta_dot_std
    return Vec3(*(n_eta[i] for i in range(3))), Vec3(*(n_eta_dot[i] for i in range(3)))
