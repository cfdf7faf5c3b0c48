"""Ending a finished ``usvjax`` command without freeing its compiled programs one by one.

At interpreter exit JAX's ``atexit`` handler clears its caches, and each compiled
program's executable, HLO module and buffer assignment is destroyed in turn, a part of
every warm command's seconds (docs/performance.md, "What a process pays after its last
line", has the figures and their commands). The memory
goes back to the operating system whole when the process ends, so the command's entry
point skips that one handler, as a compiler's driver skips freeing its data at exit
(clang's ``-disable-free``). Every other exit handler still runs, the streams are
flushed, and the exit status is the command's.
"""

from __future__ import annotations

import atexit
import os
import sys
import threading
from typing import NoReturn

__all__ = ["exit_process"]


def _flush() -> bool:
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):  # a closed pipe or stream: Python's own exit reports it
        return False
    return True


def _jax_clean_up():
    """JAX's exit handler, or None where this JAX version names it otherwise."""
    try:
        from jax._src import api  # private: JAX offers no public way to skip its clean-up
    except ImportError:
        return None
    return getattr(api, "clean_up", None)


def exit_process(code: int) -> NoReturn:
    """End the process with status ``code``, skipping JAX's clean-up of its caches.

    Where that is not plainly safe (another Python thread still runs, a stream fails to
    flush, this Python or JAX lacks the handlers it expects), or ``code`` is not a
    number, it leaves through ``sys.exit`` as usual.

    Args:
        code: the exit status.
    """
    clean_up = _jax_clean_up()
    run_handlers = getattr(atexit, "_run_exitfuncs", None)  # CPython's, undocumented
    if (not isinstance(code, int) or clean_up is None or run_handlers is None
            or threading.active_count() > 1 or not _flush()):  # fmt: skip
        sys.exit(code)
    atexit.unregister(clean_up)
    run_handlers()  # every other handler, last registered first, as at exit
    if not _flush():
        sys.exit(code)
    os._exit(code)
