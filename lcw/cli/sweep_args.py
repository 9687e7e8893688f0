"""The sweep options of the scripts: where the cases run (``--workers N`` or ``--scheduler ADDRESS``),
``--timeout S``, the results table (``--table PATH``, ``--resume``), made into the
:class:`lcw.sweeps.SweepOptions` and the started :class:`lcw.sweeps.Sweep`; a bad option is a usage error
(exit status 2)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lcw.cli.arguments import number, positive_int
from lcw.errors import LcwError
from lcw.sweeps import Sweep, SweepOptions


def add_sweep_arguments(parser: argparse.ArgumentParser, table: str | None, where: str | None = None) -> None:
    """``--workers N`` or ``--scheduler ADDRESS``, ``--timeout S``, ``--table PATH`` (default ``table``; None:
    the script's own, given to :func:`sweep_options` and described by ``where``) and ``--resume``
    (:class:`lcw.sweeps.SweepOptions`)."""
    place = parser.add_mutually_exclusive_group()
    place.add_argument(
        "--workers",
        type=positive_int,
        default=1,
        help="worker processes: 1 runs the cases in this process, N > 1 on a local Dask cluster (default 1)",
    )
    place.add_argument(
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


def sweep_options(
    parser: argparse.ArgumentParser, args: argparse.Namespace, table: str | Path | None = None
) -> SweepOptions:
    """The :class:`lcw.sweeps.SweepOptions` of the parsed sweep options (``table``: the path
    without ``--table``); sets ``args.table`` to the path used. A bad option is a usage error."""
    path = args.table if args.table is not None else table
    if path is None:
        parser.error("argument --table: this script needs the path of the results table")
    args.table = Path(path)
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


def open_sweep(parser: argparse.ArgumentParser, options: SweepOptions) -> Sweep:
    """The :class:`lcw.sweeps.Sweep` of ``options`` (:func:`sweep_options`), started (its
    cluster or its connection; use it in a ``with`` block, which closes it); an unreadable table or an
    unreachable scheduler is a usage error."""
    try:
        return Sweep(options).__enter__()
    except LcwError as exc:
        parser.error(str(exc))
