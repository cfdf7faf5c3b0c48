"""Command line: ``usvjax reproduce | run | sweep | tune | bench | cache``.

Every flag is checked before any file is written or any rollout compiled; a bad value
is one line on stderr naming it, exit code 2, no traceback. ``--json`` prints strict
JSON (``null`` for NaN) and nothing else on stdout; progress goes to stderr.

The layer that talks to a person: each module is one concept of it,
:mod:`~usvjax.cli.parser` (every subcommand and flag), :mod:`~usvjax.cli.flags` (what a
flag means against a scenario file), :mod:`~usvjax.cli.app` (the entry point and its
error contract), :mod:`~usvjax.cli.commands` (one function per subcommand),
:mod:`~usvjax.cli.cache`, :mod:`~usvjax.cli.path` and :mod:`~usvjax.cli.sea`. It is the
only part of ``usvjax`` that imports ``tuning``.
"""

from usvjax.cli.app import main
from usvjax.cli.parser import build_parser

__all__ = ["main", "build_parser"]
