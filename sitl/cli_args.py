"""Argument types shared by the SITL command lines (`reefglider-sitl`, `reefglider-bound`,
`reefglider-campaign`)."""

from __future__ import annotations

import argparse
import math

from sitl.inprocess import check_param


def number(text: str) -> float:
    """A finite number, or an argparse error naming the text."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value


def param_override(text: str) -> tuple[str, float]:
    """`NAME=VALUE`: a parameter set before the run starts, checked as the vehicle will check it
    (`sitl.inprocess.check_param`), or an argparse error saying why not."""
    name, equals, value = text.partition("=")
    if not equals or not name.strip():
        raise argparse.ArgumentTypeError(f"{text!r}: give NAME=VALUE, e.g. CTRL_TYPE=2")
    try:
        return check_param(name.strip(), number(value.strip()))
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None
