"""The collector's settings for a tracing process (usvjax.backend.heap): the ``usvjax``
command sets them, importing usvjax leaves them alone (``usvjax.settle_heap()`` asks for
them), and cycles are still collected."""

import subprocess
import sys

# main is replaced by a probe that prints the collector's state as the command left it
_CHILD = r"""
import gc, sys
default = gc.get_threshold()
import usvjax, usvjax.cli.app as app
from usvjax.backend import heap
print("import", gc.get_threshold() == default, gc.get_freeze_count() == 0)
print("public", usvjax.settle_heap is heap.settle_heap)
def probe(argv=None):
    print("command", gc.get_threshold(), gc.get_freeze_count() > 0)
    return 0
app.main = probe
app.entry()
"""


def test_the_command_settles_the_heap_and_importing_usvjax_does_not():
    from usvjax.backend.heap import _THRESHOLDS

    proc = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.splitlines() == [
        "import True True",
        "public True",
        f"command {_THRESHOLDS} True",
    ]


# a cycle, then enough allocations (more cycles) for the young generation to fill: the
# collector, not an explicit gc.collect(), frees the first
_CYCLE = r"""
import weakref
from usvjax.backend.heap import _THRESHOLDS, settle_heap
settle_heap()
class Node: pass
def cycle():
    a, b = Node(), Node()
    a.other, b.other = b, a
    return weakref.ref(a)
first = cycle()
print(first() is not None)
for _ in range(2 * _THRESHOLDS[0]):
    cycle()
print(first() is None)
"""


def test_a_cycle_made_after_settling_is_still_collected():
    proc = subprocess.run([sys.executable, "-c", _CYCLE], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["True", "True"]
