"""usvjax.backend.compile: call_in_turn gives fn's result, compiles nothing twice, and
lets one thread at a time trace."""

import threading
import time

import jax
import jax.numpy as jnp
import numpy as np

from usvjax.backend.compile import call_in_turn, jit


def _counting():
    counts = {"trace": 0, "compile": 0}
    names = {"/jax/core/compile/jaxpr_trace_duration": "trace",
             "/jax/core/compile/backend_compile_duration": "compile"}  # fmt: skip

    def listen(event, duration, **kwargs):
        if event in names:
            counts[names[event]] += 1

    jax.monitoring.register_event_duration_secs_listener(listen)
    return counts


def test_the_result_is_the_calls_and_nothing_is_compiled_twice():
    fn = jit(lambda x, y: jnp.sin(x) * y + jnp.cumsum(x))
    x, y = jnp.linspace(0.0, 3.0, 7), jnp.float64(1.5)
    counts = _counting()
    out = call_in_turn(fn, x, y)
    assert counts == {"trace": 1, "compile": 1}
    again = fn(x, y)  # the call after it finds the program compiled
    assert counts == {"trace": 1, "compile": 1}
    np.testing.assert_array_equal(np.asarray(out), np.asarray(again))
    np.testing.assert_array_equal(np.asarray(out), np.sin(np.asarray(x)) * 1.5 + np.cumsum(x))


def test_traced_arguments_go_straight_to_the_function():
    fn = jax.jit(lambda x: jnp.sin(x) * x)  # usvjax's jit, with its options, is top-level only
    g = jax.grad(lambda x: call_in_turn(fn, x))(0.7)
    np.testing.assert_allclose(float(g), np.cos(0.7) * 0.7 + np.sin(0.7), rtol=1e-14)


def test_one_thread_traces_at_a_time():
    spans = []

    def program(k):
        def f(x):
            start = time.perf_counter()
            time.sleep(0.05)  # lets another thread run, as tracing does between lines
            spans.append((start, time.perf_counter()))
            return x + k

        return jit(f)

    fns = [program(k) for k in range(3)]
    threads = [threading.Thread(target=call_in_turn, args=(f, jnp.zeros(2))) for f in fns]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    spans.sort()
    assert len(spans) == 3
    pairs = zip(spans[:-1], spans[1:], strict=True)
    assert all(a_end <= b_start for (_, a_end), (b_start, _) in pairs)
