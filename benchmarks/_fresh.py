"""Run a benchmark's child code in a fresh Python process and read its JSON row."""

from __future__ import annotations

import json
import subprocess
import sys


def fresh_row(code: str, *argv: str, label: str, env=None, cwd=None, python=None) -> dict | None:
    """The JSON object ``code`` prints last, run as ``python -c code *argv``; None (the
    child's last error line printed to stderr, prefixed by ``label``) when it fails.

    Args:
        code: the child's source.
        *argv: its command-line arguments.
        label: names the case in the error line.
        env, cwd: the child's environment and folder (None: this process's).
        python: the child's interpreter (None: this one).
    """
    proc = subprocess.run([python or sys.executable, "-c", code, *argv], capture_output=True,
                          text=True, env=env, cwd=cwd)  # fmt: skip
    if proc.returncode != 0:
        lines = proc.stderr.strip().splitlines() or ["(no output)"]
        print(f"error: {label}: {lines[-1]}", file=sys.stderr)
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])
