"""Argument types shared by the SITL command lines (`reefglider-sitl`, `reefglider-bound`)."""

from __future__ import annotations

import argparse
import math


def number(text: str) -> float:
    """A finite number, or an argparse error naming the text."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return value
