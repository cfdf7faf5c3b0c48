"""The command line's parser: every subcommand and flag, nothing run (``usvjax --help``)."""

from __future__ import annotations

import argparse
import math

from usvjax._version import __version__
from usvjax.cli.sea import add_sea_arguments

__all__ = ["build_parser", "Parser", "positive_float"]


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


class Parser(argparse.ArgumentParser):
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
        "1 %% of it for C1-C4, docs/reliability.md)",
    )


def _scenario_arg(p):
    p.add_argument(
        "--scenario",
        default=None,
        help="a scenario file (TOML): its trajectory, grid, vessel, initial state, "
        "controllers and gains, for the flags left at their defaults",
    )
    _allow_import_arg(p)


def _allow_import_arg(p):
    p.add_argument(
        "--allow-import",
        action="store_true",
        help="let the scenario's [trajectory] function = 'module:attr' import and call "
        "its module (a scenario file alone never runs code)",
    )


def _devices_arg(p):
    p.add_argument(
        "--devices",
        type=int,
        default=None,
        help="CPU devices to run on (default: one per core; XLA_FLAGS may also set it)",
    )


def build_parser() -> argparse.ArgumentParser:
    from usvjax.vessels.hull import PRESETS

    parser = Parser(prog="usvjax", description=__doc__.splitlines()[0])
    parser.add_argument("--version", action="version", version=f"usvjax {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="reproduce the paper's Tables 2/3 and Figs 4-11")
    rep.add_argument("--out", default="results", help="output folder (default: results)")
    rep.add_argument("--dt", type=positive_float, default=1e-3, help="RK4 step [s] (1e-3)")
    rep.add_argument(
        "--preset",
        default="cybership2",
        choices=sorted(PRESETS),
        help="vessel preset for plant and model (default: cybership2)",
    )
    rep.add_argument("--mode", default="continuous", choices=["continuous", "sampled"])
    rep.add_argument(
        "--ts",
        type=positive_float,
        default=None,
        help="controller sample time [s] for --mode sampled (default 0.01)",
    )
    rep.add_argument(
        "--t-final",
        type=positive_float,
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
    run.add_argument("scenario", help="the scenario file (docs/reference/scenario-format.md)")
    _allow_import_arg(run)
    run.add_argument("--out", default=None, help="output folder (default: results/<name>)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    run.add_argument("--json", action="store_true", help="print the metrics JSON to stdout")
    run.add_argument(
        "--watch",
        action="store_true",
        help="stay and run again each time the file (or a vessel file or log it names) "
        "changes: an edited value runs on the programs already compiled (Ctrl-C stops)",
    )

    ide = sub.add_parser("identify", help="fit a vessel's coefficients to logged runs (TOML spec)")
    ide.add_argument("spec", help="the spec (usvjax.identification.spec)")
    ide.add_argument("--out", default=None, help="output folder (default: results/<name>)")
    ide.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ide.add_argument("--json", action="store_true", help="print report.json to stdout")

    pr = sub.add_parser("predict", help="free-run prediction of logged runs in windows")
    pr.add_argument("vessel", help="a preset (otter, kvlcc2, ...), a vessel file, or an "
                    "identify output folder")  # fmt: skip
    pr.add_argument("data", help="a TOML file with a [data] table (usvjax.identification.data)")
    pr.add_argument("--window", type=positive_float, default=30.0, help="window [s] (30)")
    pr.add_argument("--substeps", type=int, default=10, help="RK4 steps per sample (10)")
    pr.add_argument("--hold", default="zoh", choices=["zoh", "linear"])
    pr.add_argument("--out", default=None, help="write predict.json and predict.png here")
    pr.add_argument("--no-figures", action="store_true", help="skip the PNG figure")
    pr.add_argument("--json", action="store_true", help="print the summary JSON only")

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
    sw.add_argument("--dt", type=positive_float, default=1e-3)
    sw.add_argument("--mode", default="continuous", choices=["continuous", "sampled"])
    sw.add_argument("--ts", type=positive_float, default=None)
    sw.add_argument("--t-final", type=positive_float, default=None)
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
    tu.add_argument("--ts", type=positive_float, default=None, help="sample time (0.01)")
    tu.add_argument("--dt", type=positive_float, default=2e-3)
    tu.add_argument("--t-final", type=positive_float, default=None)
    tu.add_argument("--method", default="adam", choices=["adam", "cmaes", "random", "compare"])
    tu.add_argument("--iters", type=int, default=100)
    tu.add_argument("--batch", type=int, default=32)
    tu.add_argument("--heldout", type=int, default=64)
    tu.add_argument("--variation", type=float, default=0.2)
    tu.add_argument("--seed", type=int, default=0)
    tu.add_argument("--lr", type=positive_float, default=0.05)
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
        "bench", help="throughput, the NumPy baseline, gradients (usvjax.cli.bench)"
    )
    be.add_argument("--json", action="store_true")
    be.add_argument("--quick", action="store_true")
    _devices_arg(be)

    ca = sub.add_parser("cache", help="the persistent compilation cache: info | clear")
    ca.add_argument("action", choices=["info", "clear"])
    ca.add_argument("--stale", action="store_true",
                    help="clear: only other jax/jaxlib versions' entries")  # fmt: skip
    ca.add_argument("--json", action="store_true")
    for name, p in sub.choices.items():
        # bench measures compilation, which a warm cache would hide
        if name not in ("cache", "bench"):
            p.add_argument(
                "--no-cache",
                action="store_true",
                help="no persistent compilation cache (also USVJAX_CACHE_DIR='')",
            )
    return parser
