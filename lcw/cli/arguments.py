"""Argument types with ranges, so that bad options give an argparse error ("argument --steps: 0 must be >=
1") instead of a traceback from deep inside the library."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def number(
    kind: type = float,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
) -> Callable[[str], float]:
    """An argparse ``type=`` accepting a finite ``kind`` (int or float) in [low, high] (low excluded if
    ``low_open``); with ``allow_inf``, also "inf" (for "no limit" options)."""

    def parse(text: str) -> float:
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a valid {kind.__name__}") from None
        if math.isnan(value) or (math.isinf(value) and not (allow_inf and value > 0)):
            raise argparse.ArgumentTypeError(f"{text!r} must be finite{' or inf' if allow_inf else ''}")
        if low is not None and (value <= low if low_open else value < low):
            raise argparse.ArgumentTypeError(f"{value} must be {'>' if low_open else '>='} {low}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"{value} must be <= {high}")
        return value

    parse.__name__ = kind.__name__  # argparse names the type in its messages
    return parse


positive_int = number(int, 1)
"""An integer >= 1."""

positive_float = number(float, 0.0, low_open=True)
"""A finite float > 0."""
