"""A finished command's exit (usvjax.backend.shutdown): its status, its buffered output
and the other exit handlers survive, and JAX's clean-up of its caches is what it skips."""

import subprocess
import sys

import pytest

# JAX's exit handler clears its backends first: a probe put in their place says whether
# it ran. A buffered line without a newline says whether stdout was flushed.
_CHILD = r"""
import atexit, sys
import jax
from jax._src import api
api.clear_backends = lambda **kw: print("jax clean-up ran", file=sys.stderr)
atexit.register(lambda: print("other handler ran", file=sys.stderr))
sys.stdout.write(str(int(jax.jit(lambda x: x + 1)(41))))
if sys.argv[1] == "exit_process":
    from usvjax.backend.shutdown import exit_process
    exit_process(3)
sys.exit(3)
"""


def _child(how):
    return subprocess.run([sys.executable, "-c", _CHILD, how], capture_output=True, text=True)


@pytest.mark.parametrize("how", ["exit_process", "sys.exit"])
def test_exit_keeps_status_output_and_handlers(how):
    proc = _child(how)
    assert (proc.returncode, proc.stdout) == (3, "42"), proc.stderr
    assert "other handler ran" in proc.stderr
    # the probe works: a plain exit runs JAX's clean-up, exit_process does not
    assert ("jax clean-up ran" in proc.stderr) == (how == "sys.exit")


def test_the_usvjax_command_leaves_through_it():
    from importlib.metadata import entry_points

    (script,) = entry_points(group="console_scripts", name="usvjax")
    assert script.value == "usvjax.cli.app:entry"
