"""What the scripts share: argument types with ranges (so that bad options give an argparse error, "argument
--steps: 0 must be >= 1", instead of a traceback from deep inside the library), the controller options, the
sweep options, and JSON output."""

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


# ---------------------------------------------------------------------------------------- the controller
def add_controller_arguments(
    parser: argparse.ArgumentParser, default: str | tuple[str, ...] | None = None, multiple: bool = False
) -> None:
    """``--controller NAME`` (one of :data:`lcw.controllers.CONTROLLERS`, default ``default`` or
    :data:`lcw.controllers.DEFAULT_CONTROLLER`; ``multiple``: one or more), ``--decisions N_c`` (RHC)
    and ``--set PATH=VALUE`` (repeatable changes of the controller's settings,
    :func:`lcw.controllers.with_overrides`)."""
    from lcw.controllers import CONTROLLERS, DEFAULT_CONTROLLER

    if default is None:
        default = (DEFAULT_CONTROLLER,) if multiple else DEFAULT_CONTROLLER

    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        nargs="+" if multiple else None,
        default=list(default) if multiple else default,
        metavar="NAME",
        help=f"controller{'s' if multiple else ''}: {', '.join(CONTROLLERS)} (default "
        f"{' '.join(default) if multiple else default})",
    )
    parser.add_argument("--decisions", type=number(int, 1, 1000), help="RHC: decision instants per step N_c")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="change a setting of the controller, e.g. --set disturbance.rate=inf, --set tracking.frequency=20, "
        "--set alpha=0.8 (HZD); repeatable",
    )


def controller_spec(
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
    walker: object,
    name: str | None = None,
    **kwargs: object,
) -> object:
    """The :class:`lcw.controllers.ControllerSpec` of the parsed ``--controller`` (or ``name``),
    ``--decisions`` and ``--set``; a bad combination is a usage error (exit 2) that names it."""
    from lcw.controllers import controller
    from lcw.errors import LcwError

    try:
        return controller(
            name or args.controller, walker, decisions=args.decisions, overrides=args.overrides, **kwargs
        )
    except LcwError as exc:
        parser.error(str(exc))


def controller_ref(
    parser: argparse.ArgumentParser, args: argparse.Namespace, name: str | None = None
) -> object:
    """The :class:`lcw.controllers.ControllerRef` of the parsed ``--controller`` (or ``name``),
    ``--decisions`` and ``--set``, checked by building it once (its spec is then kept for the sweep's cases in
    this process); a bad combination is a usage error (exit 2)."""
    from lcw.controllers import ControllerRef
    from lcw.errors import LcwError

    try:
        ref = ControllerRef(name or args.controller, args.decisions, tuple(args.overrides))
        ref.spec()
    except LcwError as exc:
        parser.error(str(exc))
    return ref


# ---------------------------------------------------------------------------------------- sweeps
def add_sweep_arguments(parser: argparse.ArgumentParser, table: str | None, where: str | None = None) -> None:
    """``--workers N`` or ``--scheduler ADDRESS``, ``--timeout S``, ``--table PATH`` (default ``table``; None:
    the script's own, given to :func:`sweep_options` and described by ``where``) and ``--resume``
    (:class:`lcw.sweeps.campaign.SweepOptions`)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="worker processes: 1 runs the cases in this process, N > 1 on a local Dask cluster (default 1)",
    )
    where.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="run the cases on a running Dask cluster, e.g. tcp://HOST:8786 (dask scheduler / dask worker)",
    )
    parser.add_argument(
        "--timeout",
        type=number(float, 0.0, low_open=True, allow_inf=True),
        default=600.0,
        metavar="S",
        help="wall-clock limit per case (s; inf: none; default 600); a case past it gets a 'timeout' row",
    )
    parser.add_argument(
        "--table",
        default=table,
        metavar="PATH",
        help=f"the results table, one row per case (Parquet; default {where or table})",
    )
    parser.add_argument("--resume", action="store_true", help="skip the cases already in --table")


def sweep_options(parser: argparse.ArgumentParser, args: argparse.Namespace, table: object = None) -> object:
    """The :class:`lcw.sweeps.campaign.SweepOptions` of the parsed sweep options (``table``: the path
    without ``--table``); sets ``args.table`` to the path used. A bad option is a usage error."""
    from pathlib import Path

    from lcw.errors import LcwError
    from lcw.sweeps import SweepOptions

    args.table = Path(args.table if args.table is not None else table)
    try:
        return SweepOptions(
            workers=args.workers,
            scheduler=args.scheduler,
            timeout=args.timeout,
            table=args.table,
            resume=args.resume,
        )
    except LcwError as exc:
        parser.error(str(exc))


def open_sweep(parser: argparse.ArgumentParser, options: object) -> object:
    """The :class:`lcw.sweeps.campaign.Sweep` of ``options`` (:func:`sweep_options`), started (its
    cluster or its connection; use it in a ``with`` block, which closes it); an unreadable table or an
    unreachable scheduler is a usage error."""
    from lcw.errors import LcwError
    from lcw.sweeps import Sweep

    try:
        return Sweep(options).__enter__()
    except LcwError as exc:
        parser.error(str(exc))


def writable(directory: object) -> bool:
    """True if ``directory`` exists or can be created, and a file can be written in it."""
    from pathlib import Path

    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        probe = d / ".lcw-write-test"
        probe.write_text("")
        probe.unlink()
    except OSError:
        return False
    return True


def write_json(path: object, report: dict) -> None:
    """Write ``report`` as JSON (floats exactly as Python prints them; NaN and inf as null)."""
    import json
    from pathlib import Path

    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(json.dumps(_finite(report), indent=1))


def _finite(x: object) -> object:
    """JSON-safe: NaN and inf become None, numpy scalars and arrays plain Python."""
    import math

    import numpy as np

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
