"""XLA compilations counted through JAX's compilation events
(``/jax/core/compile/backend_compile_duration``, one per compilation, cache hits
included), for the tests that assert an edited value compiles nothing: a value that
slipped into a program as a constant fails them whatever the timing."""

import jax

_EVENTS: list[str] = []


def _listener(event, duration, **kw):
    if event == "/jax/core/compile/backend_compile_duration":
        _EVENTS.append(kw.get("fun_name", "?"))


jax.monitoring.register_event_duration_secs_listener(_listener)  # once: a module is imported once


def compiled() -> int:
    """The compilations in this process so far."""
    return len(_EVENTS)


def compiles(fn, name=None) -> int:
    """How many XLA compilations ``fn()`` (its result awaited) triggers (of programs
    whose name contains ``name``, if given)."""
    before = len(_EVENTS)
    jax.block_until_ready(fn())
    return sum(1 for e in _EVENTS[before:] if name is None or name in e)
