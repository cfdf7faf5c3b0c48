"""``usvjax sweep --scenario FILE`` for a file with ``[guidance]``: a path-following sweep
(:mod:`usvjax.path_sweep`). The file sets the mission, grid and laws, so the tracking
sweep's grid and controller flags are refused when given."""

from __future__ import annotations

import argparse

__all__ = ["path_sweep_command"]

#: Flags of ``usvjax sweep`` that the file sets (their defaults: not given).
_FILE_SET = {"trajectory": "SET2", "controllers": "C2,C3,C4", "dt": 1e-3, "mode": "continuous",
             "ts": None, "t_final": None, "gains": None}  # fmt: skip


def path_sweep_command(args: argparse.Namespace, file: dict, spec) -> int:
    """Run the path-following sweep of ``file``; print its table or JSON.

    Args:
        args: the parsed ``usvjax sweep`` command line.
        file: the scenario's tables (with ``[guidance]``).
        spec: the variation model of the flags.
    """
    from usvjax.path_sweep import PathSweepConfig, print_path_table, run_path_sweep
    from usvjax.runfiles import dumps

    for name, default in _FILE_SET.items():
        if getattr(args, name) != default:
            flag = "--" + name.replace("_", "-")
            raise ValueError(f"{flag} does not apply to a path-following scenario (its "
                             "[simulation], [trajectory] and [guidance] set them)")  # fmt: skip
    if args.coordinator:
        raise ValueError("--coordinator: a path-following sweep runs in one process")
    cfg = PathSweepConfig(file=file, n=args.n, variation=spec, seed=args.seed,
                          chunk=args.chunk).validate()  # fmt: skip
    summary = run_path_sweep(cfg, args.out, figures=not args.no_figures)
    if args.json:
        print(dumps(summary))
    else:
        print_path_table(summary)
    return 0
