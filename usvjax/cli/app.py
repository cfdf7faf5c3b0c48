"""``usvjax``'s entry point: parse, switch float64 and the compilation cache on, run one
subcommand; a bad value is one line on stderr and exit code 2, never a traceback."""

from __future__ import annotations

import sys
from typing import NoReturn

from usvjax.cli.commands import COMMANDS
from usvjax.cli.flags import explicit_flags
from usvjax.cli.parser import build_parser

__all__ = ["entry", "main"]


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    args.explicit = explicit_flags(argv)

    import jax

    try:
        if args.command == "cache":  # no JAX program: no dtype, no cache folder made
            return COMMANDS["cache"](args, parser)
        # The application's choice (the library never flips it): float64 unless --dtype
        # float32 or the scenario file's dtype; the benchmark sets it per measurement.
        dtype = getattr(args, "dtype", "float64")
        if getattr(args, "scenario", None) is not None:
            from usvjax.config.scenario import scenario_dtype

            file_dtype = scenario_dtype(args.scenario)
            if dtype not in ("float64", file_dtype):
                raise ValueError(f"--dtype {dtype} conflicts with the scenario's {file_dtype}")
            dtype = file_dtype
        jax.config.update("jax_enable_x64", dtype == "float64")
        if not getattr(args, "no_cache", True):
            from usvjax.backend.cache import enable_compilation_cache

            enable_compilation_cache()
        if args.command in ("sweep", "tune", "bench"):
            from usvjax.devices import use_host_devices

            use_host_devices(args.devices)  # before any JAX operation starts a backend
        return COMMANDS[args.command](args, parser)
    except ValueError as err:  # bad input: one line naming it, not a traceback
        print(f"usvjax {args.command}: error: {err}", file=sys.stderr)
        return 2


def entry() -> NoReturn:
    """The ``usvjax`` command (and ``python -m usvjax``): :func:`main`, then the exit of
    :func:`~usvjax.backend.shutdown.exit_process`, which does not free the compiled
    programs one by one. :func:`main` itself returns, for callers in a running process.
    The command owns its process, so it also sets the garbage collector for tracing
    (:func:`~usvjax.backend.heap.settle_heap`), once its imports are done."""
    from usvjax.backend.heap import settle_heap
    from usvjax.backend.shutdown import exit_process

    settle_heap()
    exit_process(main())


if __name__ == "__main__":
    entry()
