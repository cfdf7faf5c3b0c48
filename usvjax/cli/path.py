"""``usvjax sweep`` and ``usvjax tune`` with ``--scenario FILE`` holding ``[guidance]``: a
path-following sweep (:mod:`usvjax.experiments.path_sweep`) and the tuning of a guidance law
(:mod:`tuning.path_tune`). The file sets the mission, grid and laws, so the tracking
commands' grid and controller flags are refused when given."""

from __future__ import annotations

import argparse

__all__ = ["path_sweep_command"]

#: Flags of ``usvjax sweep`` that the file sets (their defaults: not given).
_FILE_SET = {"trajectory": "SET2", "controllers": "C2,C3,C4", "dt": 1e-3, "mode": "continuous",
             "ts": None, "t_final": None, "gains": None}  # fmt: skip


def _refuse_given(args: argparse.Namespace, defaults: dict, what: str) -> None:
    """A ValueError naming the first flag of ``defaults`` given another value."""
    for name, default in defaults.items():
        # given at its default is given all the same
        if name in getattr(args, "explicit", ()) or getattr(args, name) != default:
            flag = "--" + name.replace("_", "-")
            raise ValueError(f"{flag} does not apply to {what} (the file's [simulation], "
                             "[trajectory] and [guidance] set the mission)")  # fmt: skip


def path_sweep_command(args: argparse.Namespace, file: dict, spec) -> int:
    """Run the path-following sweep of ``file``; print its table or JSON.

    Args:
        args: the parsed ``usvjax sweep`` command line.
        file: the scenario's tables (with ``[guidance]``).
        spec: the variation model of the flags.
    """
    from usvjax.experiments.path_sweep import PathSweepConfig, print_path_table, run_path_sweep
    from usvjax.experiments.runfiles import dumps

    _refuse_given(args, _FILE_SET, "a path-following sweep")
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


#: Flags of ``usvjax tune`` that do not apply to a guidance law (their defaults).
_TUNE_FILE_SET = {"trajectory": "SET1", "mode": "sampled", "ts": None, "dt": 2e-3,
                  "t_final": None, "gains": None, "cvar": None}  # fmt: skip


def path_tune_command(args: argparse.Namespace, file: dict, spec) -> int:
    """Tune the guidance law of ``file`` (:mod:`tuning.path_tune`); print the summary.

    ``--controller LOS`` or ``ILOS`` picks the law (default: the file's last),
    ``--tune lookahead,wn`` the fields.

    Args:
        args: the parsed ``usvjax tune`` command line.
        file: the scenario's tables (with ``[guidance]``).
        spec: the variation model of the flags.
    """
    from tuning.path_tune import tune_guidance
    from usvjax.experiments.runfiles import dumps

    _refuse_given(args, _TUNE_FILE_SET, "tuning a guidance law")
    if args.method != "adam":
        raise ValueError(f"--method {args.method}: a guidance law is tuned by adam only")
    kind = None if args.controller.upper() == "C4" else args.controller.lower()
    tuned = None if args.gains_to_tune is None else tuple(
        g.strip() for g in args.gains_to_tune.split(",") if g.strip())  # fmt: skip
    summary = tune_guidance(file, args.out, kind=kind, tuned=tuned, variation=spec,
                            iters=args.iters, lr=args.lr, batch=args.batch,
                            heldout=args.heldout, seed=args.seed,
                            effort_weight=args.effort_weight,
                            figures=not args.no_figures)  # fmt: skip
    if args.json:
        print(dumps(summary))
    else:
        before, after = summary["heldout_before"], summary["heldout_after"]
        print(
            f"{summary['kind'].upper()} tuned: "
            + ", ".join(
                f"{k} {summary['initial'][k]:.4g} -> {v:.4g}" for k, v in summary["tuned"].items()
            )
        )
        print(f"held-out mean |y_e| {before['mean_abs_cross_track']:.4g} -> "
              f"{after['mean_abs_cross_track']:.4g} m, loss {before['loss']:.4g} -> "
              f"{after['loss']:.4g}")  # fmt: skip
    return 0
