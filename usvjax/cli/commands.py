"""One function per subcommand: ``(args, parser) -> exit code``, each importing what it
runs when it runs (``usvjax --help`` imports no JAX program)."""

from __future__ import annotations

import sys

from usvjax.cli.cache import cache_command
from usvjax.cli.flags import labels, mode_of, refuse_file_conflicts, scenario_file

__all__ = ["COMMANDS"]


def run_command(args, parser) -> int:
    from pathlib import Path

    from usvjax.config.scenario import load_scenario
    from usvjax.experiments.runfiles import dumps
    from usvjax.experiments.scenario_run import run_scenario

    out = args.out or str(Path("results") / Path(args.scenario).stem)
    if args.watch:
        if args.json:
            raise ValueError("--watch prints a line per run and waits for edits: "
                             "it takes no --json")  # fmt: skip
        from usvjax.cli.watch import watch_scenario

        return watch_scenario(args.scenario, out, figures=not args.no_figures,
                              allow_import=args.allow_import)  # fmt: skip
    scenario = load_scenario(args.scenario, allow_import=args.allow_import)
    entries = run_scenario(scenario, out, figures=not args.no_figures)
    if args.json:
        print(dumps(entries))
    else:
        from usvjax.clock import since_process_start

        print(f"results in {out}/ ({since_process_start():.1f} s since start)", file=sys.stderr)
    return 0


def reproduce_command(args, parser) -> int:
    from usvjax.config.gains import load_gain_overrides
    from usvjax.experiments.reproduce import ReproduceConfig, reproduce
    from usvjax.experiments.runfiles import dumps

    cfg = ReproduceConfig(
        out=str(args.out),
        dt=args.dt,
        preset=args.preset,
        mode=mode_of(args, parser),
        t_final=args.t_final,
        figures=not args.no_figures,
        gains=load_gain_overrides(args.gains),
        **({"controllers": labels(args.controllers)} if args.controllers else {}),
    )
    miac = reproduce(cfg, print_tables=not args.json)
    if args.json:
        print(dumps(miac))
    return 0


def sweep_command(args, parser) -> int:
    import jax

    from usvjax.cli.sea import sea_of
    from usvjax.config.gains import load_gain_overrides
    from usvjax.experiments.runfiles import dumps
    from usvjax.experiments.sweep import SweepConfig, run_sweep
    from usvjax.experiments.variation import VariationSpec

    mode = mode_of(args, parser)
    if args.coordinator:
        check_processes(args)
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
    file = scenario_file(args)
    if file is not None and file.guidance is not None:
        from usvjax.cli.path import path_sweep_command

        return path_sweep_command(args, file, spec)
    if file is not None:
        refuse_file_conflicts(args, file)
    cfg = SweepConfig(
        trajectory=args.trajectory.upper(),
        controllers=labels(args.controllers),
        n=args.n,
        variation=spec,
        seed=args.seed,
        chunk=args.chunk,
        dt=args.dt,
        mode=mode,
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
        from usvjax.experiments.sweep_summary import print_table

        print_table(summary)
    return 0


def check_processes(args) -> None:
    from usvjax.validation import integer

    n = integer(args.num_processes, "--num-processes", minimum=1)
    integer(args.process_id, "--process-id", minimum=0, maximum=n - 1)
    host, _, port = args.coordinator.rpartition(":")
    if not host or not port.isdigit():
        raise ValueError(f"--coordinator must be host:port, got {args.coordinator!r}")


def bench_command(args, parser) -> int:
    from usvjax.cli.bench import main as bench_main

    devices = [] if args.devices is None else ["--devices", str(args.devices)]
    bench_main(["--json"] * args.json + ["--quick"] * args.quick + devices)
    return 0


def tune_command(args, parser) -> int:
    from tuning.loss import TuningSetup
    from tuning.run import print_table, tune
    from usvjax.cli.sea import sea_of
    from usvjax.config.gains import check_gains_run, load_gain_overrides, resolve_gains
    from usvjax.controllers import get_controller
    from usvjax.experiments.runfiles import dumps
    from usvjax.experiments.variation import VariationSpec

    file = scenario_file(args)
    if file is not None and file.guidance is not None:
        from usvjax.cli.path import path_tune_command

        return path_tune_command(args, file, VariationSpec(args.variation, sea=sea_of(args)))
    if file is not None:
        refuse_file_conflicts(args, file)
    scenario = TuningSetup(
        trajectory=args.trajectory.upper(),
        mode=mode_of(args, parser),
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
    controller = get_controller(args.controller).name
    given = load_gain_overrides(args.gains)
    check_gains_run(given, (controller,))
    overrides = (given or {}).get(controller)
    if scenario.file is not None:
        file_all = scenario.file.gains  # the Scenario, validated once
        check_gains_run(file_all, (controller,), "the scenario's [gains]")
        file_gains = file_all.get(controller)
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


def identify_command(args, parser) -> int:
    from pathlib import Path

    from usvjax.experiments.identify import print_report, run_identify
    from usvjax.identification.spec import load_spec

    spec = load_spec(args.spec)  # every check and every log read before any work
    out = Path(args.out or Path("results") / Path(args.spec).stem)
    report = run_identify(spec, out, progress=not args.json, figures=not args.no_figures)
    print_report(report, out, args.json)
    return 0


def predict_command(args, parser) -> int:
    from usvjax.experiments.predict import load_predict, print_summary, run_predict
    from usvjax.experiments.runfiles import dumps

    job = load_predict(args.vessel, args.data, args.window, args.substeps, args.hold)
    summary = run_predict(job, args.out, figures=not args.no_figures, progress=not args.json)
    if args.json:
        print(dumps(summary))
    else:
        print_summary(summary)
    return 0


COMMANDS = {"sweep": sweep_command, "tune": tune_command, "bench": bench_command,
            "reproduce": reproduce_command, "run": run_command, "cache": cache_command,
            "identify": identify_command, "predict": predict_command}  # fmt: skip
