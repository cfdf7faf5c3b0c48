"""Seconds since this process started, for progress lines that include import time.

``time.perf_counter()`` starts at an arbitrary point; a total that a user compares with
their wall clock must count from the process's start, imports and validation included.
On Linux that is the kernel's start time of the process (``/proc/self/stat``); elsewhere
the time this module was first imported, which is shortly after ``usvjax`` started.
"""

from __future__ import annotations

import os
import time

__all__ = ["since_process_start"]

_IMPORTED = time.monotonic()


def _linux_age() -> float | None:
    try:
        with open("/proc/self/stat") as f:
            # the command name (field 2) may hold spaces: split after its closing ')'
            fields = f.read().rsplit(")", 1)[1].split()
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return uptime - int(fields[19]) / os.sysconf("SC_CLK_TCK")  # field 22, starttime
    except (OSError, ValueError, IndexError):
        return None


_OFFSET = _linux_age()
_OFFSET = 0.0 if _OFFSET is None or _OFFSET < 0 else _OFFSET


def since_process_start() -> float:
    """Seconds since the process started (see the module docstring)."""
    return _OFFSET + time.monotonic() - _IMPORTED
