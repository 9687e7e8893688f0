"""What the scripts write: JSON reports that never hold NaN (:func:`write_json`), into directories checked
first (:func:`writable`)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np


def writable(directory: str | Path) -> bool:
    """True if ``directory`` exists or can be created, and a file can be written in it."""
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / ".lcw-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError:
        return False
    return True


def write_json(path: str | Path, report: dict) -> None:
    """Write ``report`` as JSON (floats exactly as Python prints them; NaN and inf as null)."""
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_finite(report), indent=1))


def arguments_record(args: argparse.Namespace) -> dict:
    """The parsed command line as JSON can hold it: paths as strings, and what is neither a number, a string
    nor a list of them (a settings file read, say) by its ``name``."""
    return {k: _plain(v) for k, v in vars(args).items()}


def _plain(x: object) -> object:
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, Path):
        return str(x)
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return getattr(x, "name", str(x))


def _finite(x: object) -> object:
    """JSON-safe: NaN and inf become None, numpy scalars and arrays plain Python."""
    if isinstance(x, dict):
        return {str(k): _finite(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_finite(v) for v in x]
    if isinstance(x, np.ndarray):
        return _finite(x.tolist())
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
