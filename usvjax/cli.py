"""Command line: ``usvjax reproduce | run | sweep | tune | bench``.

Every flag is checked before any file is written or any rollout compiled; a bad value
is one line on stderr naming it, exit code 2, no traceback. ``--json`` prints strict
JSON (``null`` for NaN) and nothing else on stdout; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import math
import sys

from usvjax._version import __version__
from usvjax.cli_sea import add_sea_arguments

__all__ = ["main", "build_parser"]


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


class _Parser(argparse.ArgumentParser):
    """argparse with its errors as one line (no usage block), exit code 2."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def _gains_arg(rep):
    rep.add_argument(
        "--gains",
        default=None,
        help="per-controller gain overrides: a JSON file or inline JSON, "
        'e.g. \'{"C4": {"Kv": 50}}\'',
    )


def _dtype_arg(p):
    p.add_argument(
        "--dtype",
        default="float64",
        choices=["float64", "float32"],
        help="floating type of every rollout (default float64; float32 MIAC is within "
        "1 %% of it for C1-C4, README)",
    )


def _scenario_arg(p):
    p.add_argument(
        "--scenario",
        default=None,
        help="a scenario file (TOML): its trajectory, grid, vessel, initial state, "
        "controllers and gains, for the flags left at their defaults",
    )


def _devices_arg(p):
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="CPU devices to run on (default: one per core; XLA_FLAGS may also set it)",
    )


def build_parser() -> argparse.ArgumentParser:
    from usvjax.vessel import PRESETS

    parser = _Parser(prog="usvjax", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"usvjax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="reproduce the paper's Tables 2/3 and Figs 4-11")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--dt", type=_positive_float, default=1e-3, help="RK4 step [s] (1e-3)")
    rep.add_argument(
        "--preset",
        default="cybership2",
        choices=sorted(PRESETS),
        help="vessel preset for plant and model (default: cybership2)",
    )
    rep.add_argument("--mode", default="continuous", choices=["continuous", "sampled"])
    rep.add_argument(
        "--ts",
        type=_positive_float,
        default=None,
        help="controller sample time [s] for --mode sampled (default 0.01)",
    )
    rep.add_argument(
        "--t-final",
        type=_positive_float,
        default=None,
        help="truncate every trajectory to this horizon [s] (quick checks)",
    )
    rep.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    rep.add_argument(
        "--controllers", default=None, help="comma-separated labels (default: C1,C2,C3,C4)"
    )
    _gains_arg(rep)
    _dtype_arg(rep)
    rep.add_argument("--json", action="store_true", help="print miac.json to stdout")

    run = sub.add_parser("run", help="run a scenario file (TOML): metrics and figures")
    run.add_argument("scenario", help="the scenario file (README, Scenario files)")
    run.add_argument("--out", default=None, help="output folder (default: results/<name>)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--json", action="store_true", help="print the metrics JSON to stdout")

    sw = sub.add_parser("sweep", help="Monte-Carlo robustness sweep over perturbed vessels")
    _scenario_arg(sw)
    sw.add_argument("--trajectory", default="SET2")
    sw.add_argument("--controllers", default="C2,C3,C4", help="comma-separated labels")
    sw.add_argument("--n", type=int, default=1000, help="number of sampled vessels")
    sw.add_argument("--variation", type=float, default=0.2,
                    help="relative spread of every coefficient and scale, in [0, 1)")  # fmt: skip
    sw.add_argument("--distribution", default="uniform", choices=["uniform", "normal"])
    sw.add_argument("--seed", type=int, default=0)
    sw.add_argument("--out", required=True, help="output folder (resumable)")
    sw.add_argument("--chunk", type=int, default=None,
                    help="rollouts per chunk (default: n / devices, at most 1024)")  # fmt: skip
    sw.add_argument("--dt", type=_positive_float, default=1e-3)
    sw.add_argument("--mode", default="continuous", choices=["continuous", "sampled"])
    sw.add_argument("--ts", type=_positive_float, default=None)
    sw.add_argument("--t-final", type=_positive_float, default=None)
    sw.add_argument("--nonlinear-damping", action="store_true",
                    help="true plant with the 2004 nonlinear damping")  # fmt: skip
    sw.add_argument("--no-dm", action="store_true", help="switch d_m (44)-(46) off")
    sw.add_argument("--dm-scale", type=float, default=1.0, help="nominal d_m scale")
    sw.add_argument("--no-figures", action="store_true")
    sw.add_argument("--no-sensitivity", action="store_true",
                    help="skip the autodiff sensitivity at the nominal point")  # fmt: skip
    _gains_arg(sw)
    sw.add_argument("--json", action="store_true", help="print the summary JSON to stdout")
    add_sea_arguments(sw)
    sw.add_argument("--coordinator", default=None,
                    help="host:port of jax.distributed's coordinator (multi-process)")  # fmt: skip
    sw.add_argument("--num-processes", type=int, default=None)
    sw.add_argument("--process-id", type=int, default=None)
    _dtype_arg(sw)
    _devices_arg(sw)

    tu = sub.add_parser("tune", help="tune controller gains against a differentiable MIAC loss")
    _scenario_arg(tu)
    tu.add_argument("--controller", default="C4")
    tu.add_argument("--trajectory", default="SET1")
    tu.add_argument("--mode", default="sampled", choices=["continuous", "sampled"])
    tu.add_argument("--ts", type=_positive_float, default=None, help="sample time (0.01)")
    tu.add_argument("--dt", type=_positive_float, default=2e-3)
    tu.add_argument("--t-final", type=_positive_float, default=None)
    tu.add_argument("--method", default="adam", choices=["adam", "cmaes", "random", "compare"])
    tu.add_argument("--iters", type=int, default=100)
    tu.add_argument("--batch", type=int, default=32)
    tu.add_argument("--heldout", type=int, default=64)
    tu.add_argument("--variation", type=float, default=0.2)
    tu.add_argument("--seed", type=int, default=0)
    tu.add_argument("--lr", type=_positive_float, default=0.05)
    tu.add_argument("--effort-weight", type=float, default=1.0)
    tu.add_argument("--cvar", type=float, default=None, help="tune the worst fraction")
    tu.add_argument("--gains-to-tune", "--tune", default=None, help="comma-separated gain names")
    _gains_arg(tu)
    tu.add_argument("--out", required=True)
    tu.add_argument("--no-figures", action="store_true")
    tu.add_argument("--json", action="store_true", help="print the summary JSON")
    add_sea_arguments(tu)
    _dtype_arg(tu)
    _devices_arg(tu)

    be = sub.add_parser(
        "bench", help="throughput, the NumPy baseline, gradients (usvjax.benchmark)"
    )
    be.add_argument("--json", action="store_true")
    be.add_argument("--quick", action="store_true")
    _devices_arg(be)
    return parser


def _sample_time(args, parser) -> float | None:
    """--ts, defaulting to the paper's 0.01 s in sampled mode; refused in continuous mode."""
    if args.mode == "continuous" and args.ts is not None:
        parser.error("--ts needs --mode sampled")
    if args.mode == "sampled" and args.ts is None:
        return 0.01
    return args.ts


def _scenario_file(args) -> dict | None:
    """The tables of ``--scenario FILE`` (validated), or None."""
    if args.scenario is None:
        return None
    from usvjax.scenario import load_scenario

    return load_scenario(args.scenario).source


def _labels(text: str | None) -> tuple[str, ...] | None:
    if text is None:
        return None
    return tuple(c.strip().upper() for c in text.split(",") if c.strip())


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)

    import jax

    commands = {"sweep": _sweep, "tune": _tune, "bench": _bench, "reproduce": _reproduce,
                "run": _run}  # fmt: skip
    try:
        # The application's choice (the library never flips it): float64 unless --dtype
        # float32 or the scenario file's dtype; the benchmark sets it per measurement.
        dtype = getattr(args, "dtype", "float64")
        if getattr(args, "scenario", None) is not None:
            from usvjax.scenario import scenario_dtype

            file_dtype = scenario_dtype(args.scenario)
            if dtype not in ("float64", file_dtype):
                raise ValueError(f"--dtype {dtype} conflicts with the scenario's {file_dtype}")
            dtype = file_dtype
        jax.config.update("jax_enable_x64", dtype == "float64")
        if args.command in ("sweep", "tune", "bench"):
            from usvjax.devices import use_host_devices

            use_host_devices(args.devices)  # before any JAX operation starts a backend
        return commands[args.command](args, parser)
    except ValueError as err:  # bad input: one line naming it, not a traceback
        print(f"usvjax {args.command}: error: {err}", file=sys.stderr)
        return 2


def _run(args, parser) -> int:
    from pathlib import Path

    from usvjax.runfiles import dumps
    from usvjax.scenario import load_scenario
    from usvjax.scenario_run import run_scenario

    scenario = load_scenario(args.scenario)
    out = args.out or str(Path("results") / Path(args.scenario).stem)
    entries = run_scenario(scenario, out, figures=not args.no_figures)
    if args.json:
        print(dumps(entries))
    else:
        print(f"results in {out}/", file=sys.stderr)
    return 0


def _reproduce(args, parser) -> int:
    from usvjax.gainfile import load_gain_overrides
    from usvjax.reproduce import ReproduceConfig, reproduce
    from usvjax.runfiles import dumps

    cfg = ReproduceConfig(
        out=str(args.out),
        dt=args.dt,
        preset=args.preset,
        mode=args.mode,
        ts=_sample_time(args, parser),
        t_final=args.t_final,
        figures=not args.no_figures,
        gains=load_gain_overrides(args.gains),
        **({"controllers": _labels(args.controllers)} if args.controllers else {}),
    )
    miac = reproduce(cfg, print_tables=not args.json)
    if args.json:
        print(dumps(miac))
    return 0


def _sweep(args, parser) -> int:
    import jax

    from usvjax.cli_sea import sea_of
    from usvjax.gainfile import load_gain_overrides
    from usvjax.runfiles import dumps
    from usvjax.sweep import SweepConfig, run_sweep
    from usvjax.variation import VariationSpec

    ts = _sample_time(args, parser)
    if args.coordinator:
        _check_processes(args)
        # before anything touches JAX: the config's checks start its backend
        jax.distributed.initialize(args.coordinator, args.num_processes, args.process_id)
    spec = VariationSpec(
        relative=args.variation,
        distribution=args.distribution,
        nonlinear_damping=args.nonlinear_damping,
        dm=not args.no_dm,
        dm_scale=args.dm_scale,
        sea=sea_of(args),
    )
    file = _scenario_file(args)
    if file is not None and "guidance" in file:
        from usvjax.cli_path import path_sweep_command

        return path_sweep_command(args, file, spec)
    cfg = SweepConfig(
        trajectory=args.trajectory.upper(),
        controllers=_labels(args.controllers),
        n=args.n,
        variation=spec,
        seed=args.seed,
        chunk=args.chunk,
        dt=args.dt,
        mode=args.mode,
        ts=ts,
        t_final=args.t_final,
        gains=load_gain_overrides(args.gains),
        file=file,
    ).validate()
    summary = run_sweep(
        cfg, args.out, figures=not args.no_figures, with_sensitivity=not args.no_sensitivity
    )
    if summary is None:  # not process 0
        return 0
    if args.json:
        print(dumps(summary))
    else:
        from usvjax.sweep_summary import print_table

        print_table(summary)
    return 0


def _check_processes(args) -> None:
    from usvjax.validation import integer

    n = integer(args.num_processes, "--num-processes", minimum=1)
    integer(args.process_id, "--process-id", minimum=0, maximum=n - 1)
    host, _, port = args.coordinator.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--coordinator must be host:port, got {args.coordinator!r}")


def _bench(args, parser) -> int:
    from usvjax.benchmark import main as bench_main

    devices = [] if args.devices is None else ["--devices", str(args.devices)]
    bench_main(["--json"] * args.json + ["--quick"] * args.quick + devices)
    return 0


def _tune(args, parser) -> int:
    from tuning.loss import Scenario
    from tuning.run import print_table, tune
    from usvjax.cli_sea import sea_of
    from usvjax.controllers import get_controller
    from usvjax.gainfile import load_gain_overrides, resolve_gains
    from usvjax.runfiles import dumps
    from usvjax.variation import VariationSpec

    file = _scenario_file(args)
    if file is not None and "guidance" in file:
        from usvjax.cli_path import path_tune_command

        return path_tune_command(args, file, VariationSpec(args.variation, sea=sea_of(args)))
    scenario = Scenario(
        trajectory=args.trajectory.upper(),
        mode=args.mode,
        ts=_sample_time(args, parser),
        dt=args.dt,
        t_final=args.t_final,
        variation=VariationSpec(args.variation, sea=sea_of(args)),
        file=file,
    ).validate()
    tuned = (
        None
        if args.gains_to_tune is None
        else tuple(g.strip() for g in args.gains_to_tune.split(",") if g.strip())
    )
    controller = args.controller.upper()
    overrides = (load_gain_overrides(args.gains) or {}).get(controller)
    if scenario.file is not None:
        from usvjax.scenario import parse_scenario

        file_gains = parse_scenario(scenario.file).gains.get(get_controller(controller).name)
        if overrides is not None and file_gains is not None:
            raise ValueError(f"--gains and the scenario's [gains.{controller}] both set the gains")
        overrides = overrides if file_gains is None else file_gains
    summary = tune(
        controller,
        scenario=scenario,
        method=args.method,
        iters=args.iters,
        batch=args.batch,
        heldout=args.heldout,
        seed=args.seed,
        out=args.out,
        tuned=tuned,
        effort_weight=args.effort_weight,
        cvar=args.cvar,
        lr=args.lr,
        figures=not args.no_figures,
        base=None if overrides is None else resolve_gains(controller, overrides),
    )
    if args.json:
        print(dumps(summary))
    else:
        print_table(summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
