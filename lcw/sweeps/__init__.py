"""The sweep engine: a list of cases (:mod:`lcw.sweeps.cases`: the case protocol, :class:`CaseFields`,
:func:`flat`, :func:`grid`) run in this process or on Dask (:class:`Sweep`, :class:`SweepOptions`,
:mod:`lcw.sweeps.campaign`), one row per case in a Parquet table (:mod:`lcw.sweeps.table`), each case within
its wall-clock limit (:mod:`lcw.sweeps.timeouts`), with a progress bar (:class:`Progress`).

Generic: it knows no walker and no controller (a case names its own, e.g. by a
:class:`lcw.controllers.ControllerRef`); the studies on it are in :mod:`lcw.studies`.
"""

from lcw.sweeps.campaign import FAULTS, Sweep, SweepOptions, chunk_size, execute, failures, summary
from lcw.sweeps.cases import Case, CaseFields, flat, grid
from lcw.sweeps.progress import Progress
from lcw.sweeps.table import read_rows, write_rows
from lcw.sweeps.timeouts import CaseTimeout, time_limit

__all__ = [
    "FAULTS",
    "Case",
    "CaseFields",
    "CaseTimeout",
    "Progress",
    "Sweep",
    "SweepOptions",
    "chunk_size",
    "execute",
    "failures",
    "flat",
    "grid",
    "read_rows",
    "summary",
    "time_limit",
    "write_rows",
]
