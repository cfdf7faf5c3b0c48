"""What the flags mean beside a scenario file: given or left at a default, the file's or
the flag's, or a conflict refused in one line."""

from __future__ import annotations

import argparse

from usvjax.cli.parser import build_parser

__all__ = ["mode_of", "scenario_file", "labels", "explicit_flags", "refuse_file_conflicts"]


def mode_of(args, parser):
    """The mode object of --mode and --ts (the paper's Ts = 0.01 s when sampled without
    --ts); --ts is refused in continuous mode."""
    from usvjax.simulation.modes import as_mode

    if args.mode == "continuous" and args.ts is not None:
        parser.error("--ts needs --mode sampled")
    if args.mode == "sampled" and args.ts is None:
        return as_mode("sampled", 0.01)
    return as_mode(args.mode, args.ts)


def scenario_file(args):
    """The :class:`~usvjax.config.scenario.Scenario` of ``--scenario FILE``, read and
    validated once (every later stage takes it), or None."""
    if args.scenario is None:
        return None
    from usvjax.config.scenario import load_scenario

    return load_scenario(args.scenario, allow_import=args.allow_import)


def labels(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    return tuple(c.strip().upper() for c in text.split(",") if c.strip())


def explicit_flags(argv: list[str] | None) -> set[str]:
    """The destinations of the flags given on the command line (not left at a default):
    a flag given at its default value is still given, and is honoured or refused."""
    quiet = build_parser()
    for p in (quiet, *quiet._subparsers._group_actions[0].choices.values()):
        for action in p._actions:
            if action.dest not in ("command", "help", "version", "action"):
                action.default = argparse.SUPPRESS
    return set(vars(quiet.parse_args(argv)))


#: Where a scenario file sets what a flag of ``sweep`` or ``tune`` sets.
_FILE_FLAGS = {"trajectory": ("trajectory", "kind"), "dt": ("simulation", "dt"),
               "mode": ("simulation", "mode"), "ts": ("simulation", "ts"),
               "t_final": ("simulation", "t_final"), "controllers": ("controllers", "list"),
               "controller": ("controllers", "list")}  # fmt: skip


def refuse_file_conflicts(args, sc) -> None:
    """A flag given explicitly against a scenario file (a checked
    :class:`~usvjax.config.scenario.Scenario`) that sets the same thing otherwise is
    refused, naming both values (the file's value would win silently)."""
    file = sc.source  # which tables and keys the file gives
    ours = {"trajectory": sc.trajectory.name, "dt": sc.dt, "mode": sc.mode.name,
            "ts": getattr(sc.mode, "ts", None),
            "t_final": sc.t_final, "controllers": ",".join(sc.controllers)}  # fmt: skip
    for name, (table, key) in _FILE_FLAGS.items():
        if name not in args.explicit or name == "controller":
            continue
        if table not in file or key not in file[table]:
            continue  # the file leaves it out: the flag's
        given = getattr(args, name)
        given = given.upper() if name in ("trajectory", "controllers") else given
        given = ",".join(labels(given)) if name == "controllers" else given
        if given != ours[name]:
            flag = "--" + name.replace("_", "-")
            raise ValueError(
                f"{flag} = {getattr(args, name)!r} conflicts with the scenario "
                f"file's [{table}] {key} = {ours[name]!r} (leave one out)"
            )
