"""The sea flags of ``usvjax sweep`` and ``usvjax tune``: the variation model's sea states,
current and sensor noise (:class:`~usvjax.elements.sea_variation.SeaVariation`).

Every value is text until :func:`sea_of` parses it; a bad one is a ``ValueError`` naming
the flag (the command line turns it into one line and exit code 2).
"""

from __future__ import annotations

import argparse

__all__ = ["add_sea_arguments", "sea_of"]


def add_sea_arguments(p: argparse.ArgumentParser) -> None:
    """Add the sea flags to the sub-command ``p``.

    Args:
        p: the sub-command's parser.
    """
    g = p.add_argument_group("sea (docs/guides/sweeps.md, At sea)")
    g.add_argument("--sea-states", default=None,
                   help="JONSWAP sea states HS:TP[,HS:TP...] [m:s]; sample i meets state "
                        "i mod K, e.g. 0:1,0.05:1.2,0.1:1.5")  # fmt: skip
    g.add_argument(
        "--wave-direction",
        default=None,
        help="where the waves travel towards [deg] (default: uniform per sample)",
    )
    g.add_argument("--wave-components", default="100", help="components per sea (100)")
    g.add_argument(
        "--current", default=None, help="current speed [m/s]: V or LO:HI drawn uniformly per sample"
    )
    g.add_argument(
        "--current-direction",
        default=None,
        help="where the current flows towards [deg] (default: uniform per sample)",
    )
    g.add_argument(
        "--eta-std", default=None, help="pose noise std at level 1: S or SX,SY,SPSI [m, m, rad]"
    )
    g.add_argument(
        "--eta-dot-std",
        default=None,
        help="velocity noise std at level 1: S or three [m/s, m/s, rad/s]",
    )
    g.add_argument(
        "--noise-level",
        default="1",
        help="multiplier of both noise stds: L or LO:HI drawn uniformly (1)",
    )


def _number(text: str, flag: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise ValueError(f"{flag} expects numbers, got {text!r}") from None


def _numbers(text: str, flag: str, sep: str) -> list[float]:
    return [_number(part, flag) for part in text.split(sep)]


def _range(text: str, flag: str):
    values = _numbers(text, flag, ":")
    if len(values) not in (1, 2):
        raise ValueError(f"{flag} must be V or LO:HI, got {text!r}")
    return values[0] if len(values) == 1 else tuple(values)


#: The model's names of the values, as the flags name them.
_FLAGS = {"sea state hs": "--sea-states HS", "sea state tp": "--sea-states TP",
          "wave_direction_deg": "--wave-direction", "wave_components": "--wave-components",
          "current_speed": "--current", "current_direction_deg": "--current-direction",
          "eta_std": "--eta-std", "eta_dot_std": "--eta-dot-std",
          "noise_level": "--noise-level"}  # fmt: skip


def _checked(kwargs: dict):
    """The SeaVariation of ``kwargs``; its check's error names the flag, not the field."""
    from usvjax.elements.sea_variation import SeaVariation

    try:
        return SeaVariation(**kwargs)
    except ValueError as err:
        message = str(err)
        for name in sorted(_FLAGS, key=len, reverse=True):
            if message.startswith(name):
                message = _FLAGS[name] + message[len(name) :]
                break
        raise ValueError(message) from None


def sea_of(args: argparse.Namespace):
    """The :class:`~usvjax.elements.sea_variation.SeaVariation` of the flags, or None if no flag
    asks for a sea (waves, current or noise).

    Args:
        args: the parsed command line.
    """
    kwargs = {}
    if args.sea_states is not None:
        states = []
        for part in args.sea_states.split(","):
            pair = _numbers(part, "--sea-states", ":")
            if len(pair) != 2:
                raise ValueError(f"--sea-states expects HS:TP pairs, got {part!r}")
            states.append(tuple(pair))
        kwargs["sea_states"] = tuple(states)
    if args.wave_direction is not None:
        kwargs["wave_direction_deg"] = _number(args.wave_direction, "--wave-direction")
    components = _number(args.wave_components, "--wave-components")
    if components != int(components):
        raise ValueError(f"--wave-components must be a whole number, got {args.wave_components!r}")
    kwargs["wave_components"] = int(components)
    if args.current is not None:
        kwargs["current_speed"] = _range(args.current, "--current")
    if args.current_direction is not None:
        kwargs["current_direction_deg"] = _number(args.current_direction, "--current-direction")
    for flag, key, text in (("--eta-std", "eta_std", args.eta_std),
                            ("--eta-dot-std", "eta_dot_std", args.eta_dot_std)):  # fmt: skip
        if text is not None:
            values = _numbers(text, flag, ",")
            if len(values) not in (1, 3):
                raise ValueError(f"{flag} must be one number or three, got {text!r}")
            kwargs[key] = values[0] if len(values) == 1 else tuple(values)
    kwargs["noise_level"] = _range(args.noise_level, "--noise-level")
    sea = _checked(kwargs)
    if not (sea.has_waves or sea.has_current or sea.has_noise):
        for flag, given in (("--wave-direction", args.wave_direction),
                            ("--current-direction", args.current_direction)):  # fmt: skip
            if given is not None:
                raise ValueError(f"{flag} without --sea-states / --current has nothing to steer")
        return None
    if args.wave_direction is not None and not sea.has_waves:
        raise ValueError("--wave-direction needs --sea-states")
    if args.current_direction is not None and not sea.has_current:
        raise ValueError("--current-direction needs --current with a positive speed")
    return sea
