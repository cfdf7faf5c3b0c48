"""A scenario file's ``[sensors]`` table: measurement noise and delay
(:mod:`usvjax.config.scenario`).

::

    [sensors] eta_std, eta_dot_std (one number or three, >= 0), seed: Gaussian noise on
              what the controller measures (:mod:`usvjax.elements.sensors`);
              delay [s]: the measurement delay of sampled mode, a whole multiple of ts
              (:class:`usvjax.simulation.modes.Sampled`)
"""

from __future__ import annotations

from usvjax.elements.sensors import SensorNoise, sensor_noise
from usvjax.validation import real

__all__ = ["sensor_noise_of", "delay_of"]


#: A noise's standard deviation past which the measurement is not a measurement [m, rad,
#: m/s, rad/s].
_MAX_STD = 1e3


def _std(value, key: str):
    where = f"[sensors] {key}"
    if isinstance(value, list):
        if len(value) != 3:
            raise ValueError(f"{where} must be a list of three numbers, got {value!r}")
        return [real(v, f"{where}[{i}]", nonnegative=True, maximum=_MAX_STD)
                for i, v in enumerate(value)]  # fmt: skip
    return real(value, where, nonnegative=True, maximum=_MAX_STD)


def sensor_noise_of(table: dict) -> SensorNoise | None:
    """The noise of a validated ``[sensors]`` table (its keys checked), or None.

    Args:
        table: the ``[sensors]`` table.
    """
    noise_keys = {"eta_std", "eta_dot_std", "seed"}
    if not noise_keys & set(table):
        return None
    seed = table.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int):
        raise ValueError(f"[sensors] seed must be an integer, got {seed!r}")
    return sensor_noise(_std(table.get("eta_std", 0.0), "eta_std"),
                        _std(table.get("eta_dot_std", 0.0), "eta_dot_std"), seed)  # fmt: skip


def delay_of(table: dict, mode: str, ts) -> int:
    """The measurement delay of a ``[sensors]`` table, in samples (0 without one).

    Args:
        table: the ``[sensors]`` table.
        mode: the scenario's mode.
        ts: its sample time (sampled mode).
    """
    if "delay" not in table:
        return 0
    delay = real(table["delay"], "[sensors] delay", positive=True)
    if mode != "sampled":
        raise ValueError("[sensors] delay needs mode = 'sampled' (a delay of whole samples)")
    samples = round(delay / ts)
    if samples < 1 or abs(samples * ts - delay) > 1e-9 * delay:
        raise ValueError(f"[sensors] delay = {delay} s must be a whole multiple of ts = {ts} s")
    return samples
