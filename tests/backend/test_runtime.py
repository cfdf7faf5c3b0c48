"""The XLA:CPU small-loop option: when usvjax sets it, when it leaves XLA_FLAGS alone, and
that a rollout gives the same numbers (to rounding) with and without it."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from usvjax.backend.runtime import SMALL_LOOP_BYTES, configure_xla_cpu, small_loop_flag


def test_the_flag_is_added_to_what_is_there():
    env = {"XLA_FLAGS": "--xla_force_host_platform_device_count=2"}
    assert configure_xla_cpu(env)
    assert env["XLA_FLAGS"].split() == [
        "--xla_force_host_platform_device_count=2",
        f"--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold={SMALL_LOOP_BYTES}",
    ]
    empty = {}
    assert configure_xla_cpu(empty) and empty["XLA_FLAGS"] == small_loop_flag()


def test_the_users_choice_stands():
    mine = "--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold=0"
    env = {"XLA_FLAGS": mine}
    assert not configure_xla_cpu(env) and env["XLA_FLAGS"] == mine
    off = {"USVJAX_XLA_DEFAULTS": "0", "XLA_FLAGS": "--xla_cpu_enable_fast_math=false"}
    assert not configure_xla_cpu(off) and off["XLA_FLAGS"] == "--xla_cpu_enable_fast_math=false"
    assert not configure_xla_cpu(off := {"USVJAX_XLA_DEFAULTS": "0"}) and "XLA_FLAGS" not in off


@pytest.mark.skipif(
    os.environ.get("USVJAX_XLA_DEFAULTS", "").strip() == "0",
    reason="the suite runs with the option switched off",
)
def test_importing_usvjax_sets_it_in_this_process():
    # the suite imported usvjax before any test ran, before JAX's client started
    assert small_loop_flag() in os.environ.get("XLA_FLAGS", "")


_CHILD = r"""
import json, os, jax
jax.config.update("jax_enable_x64", True)
import usvjax
# the rollout of tests/config/test_validation.py: with the option, a compiled program
m = usvjax.simulate("C4", "SET1", dt=1e-2, t_final=5.0,
                    gains=usvjax.smc_gains(Kv=10.0, xi=5.0)).metrics
print(json.dumps({"miac": [float(x) for x in m.miac], "flags": os.environ.get("XLA_FLAGS", "")}))
"""


def test_a_rollout_is_the_same_with_and_without_the_option():
    rows = []
    for defaults in ("1", "0"):
        env = {k: v for k, v in os.environ.items() if k != "XLA_FLAGS"}
        env["USVJAX_XLA_DEFAULTS"] = defaults
        proc = subprocess.run([sys.executable, "-c", _CHILD], env=env, capture_output=True,
                              text=True, check=True)  # fmt: skip
        rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    with_option, without = rows
    assert small_loop_flag() in with_option["flags"] and "small_while" not in without["flags"]
    # the same operations, fused into one kernel or not: equal to rounding, not bitwise
    np.testing.assert_allclose(with_option["miac"], without["miac"], rtol=1e-12, atol=0)
