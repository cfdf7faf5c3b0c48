"""Command line: ``usvjax reproduce`` (more subcommands arrive with later issues)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive finite number, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    from usvjax.vessel import PRESETS

    parser = argparse.ArgumentParser(prog="usvjax", description=__doc__)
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
        "--gains",
        type=Path,
        default=None,
        help='JSON of per-controller gain overrides, e.g. {"C4": {"Kv": 50}}',
    )
    rep.add_argument("--json", action="store_true", help="print miac.json to stdout")
    return parser


def _load_gains(path: Path | None):
    if path is None:
        return None
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise ValueError(f"cannot read gains file {str(path)!r}: {err}") from None
    if not isinstance(data, dict) or not all(isinstance(v, dict) for v in data.values()):
        raise ValueError('gains file must map controller labels to gain dicts: {"C4": {...}}')
    return data


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)

    import jax

    # The application wants float64: the sliding-mode errors (~1e-4 m) sit far below
    # float32's resolution at positions of tens of metres. The library never does this.
    jax.config.update("jax_enable_x64", True)

    from usvjax.reproduce import ReproduceConfig, reproduce

    if args.command == "reproduce":
        ts = args.ts
        if args.mode == "sampled" and ts is None:
            ts = 0.01
        if args.mode == "continuous" and ts is not None:
            parser.error("--ts needs --mode sampled")
        try:
            cfg = ReproduceConfig(
                out=str(args.out),
                dt=args.dt,
                preset=args.preset,
                mode=args.mode,
                ts=ts,
                t_final=args.t_final,
                figures=not args.no_figures,
                gains=_load_gains(args.gains),
            )
            miac = reproduce(cfg, print_tables=not args.json)
        except ValueError as err:  # bad input: a message, not a traceback
            print(f"usvjax reproduce: error: {err}", file=sys.stderr)
            return 2
        if args.json:
            print(json.dumps(miac, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
