"""How many devices a command runs on: every CPU core by default, decided before JAX starts.

On the CPU, XLA gives one device per process unless told otherwise, so a sweep would
use one core of many. :func:`use_host_devices` asks for one CPU device per core
(``os.cpu_count()``) before JAX's backends start, unless the user chose: ``--devices
N`` (``n``) wins, then an explicit ``--xla_force_host_platform_device_count`` in
``XLA_FLAGS``. On a GPU or TPU the real devices are used whatever this says: the
setting only shapes the CPU client.
"""

from __future__ import annotations

import os

import jax

from usvjax.backend.runtime import backends_started

__all__ = ["use_host_devices", "FORCE_FLAG"]

FORCE_FLAG = "--xla_force_host_platform_device_count"


def use_host_devices(n: int | None = None) -> int | None:
    """Ask for ``n`` CPU devices (default: one per core); return the count asked for.

    Returns None where nothing was asked: an explicit ``XLA_FLAGS`` choice stands, or
    JAX's backends have already started with what ``n`` asks (in-process callers).

    Raises:
        ValueError: ``n`` is not a positive integer, or the backends already run with
            another number of devices.
    """
    if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 1):
        raise ValueError(f"--devices must be a positive integer, got {n!r}")
    flags = os.environ.get("XLA_FLAGS", "")
    if n is None and FORCE_FLAG in flags:
        return None
    want = n if n is not None else max(1, os.cpu_count() or 1)
    if backends_started():
        if n is not None and jax.local_device_count("cpu") != n:
            raise ValueError(
                f"--devices {n}: JAX already runs with {jax.local_device_count('cpu')} CPU "
                "device(s) in this process; the device count is fixed when JAX starts"
            )
        return None
    if n is not None and FORCE_FLAG in flags:
        # --devices wins over the environment's choice
        os.environ["XLA_FLAGS"] = " ".join(f for f in flags.split() if FORCE_FLAG not in f)
    jax.config.update("jax_num_cpu_devices", want)
    return want
