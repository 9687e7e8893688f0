"""The sweep engine: a list of cases (:mod:`lcw.sweeps.cases`), run in this process or on Dask, one
row per case in a table (:mod:`lcw.sweeps.table`).

Where the cases run (:class:`SweepOptions`):

- ``workers=1``: in this process, one after the other (Dask is not imported);
- ``workers=N``: on N worker processes of this machine (:mod:`lcw.sweeps.local`; Dask is not imported),
  forked from this process on Linux, so that they start with what it has imported and built;
- ``scheduler="tcp://HOST:PORT"``: on the workers of a running Dask cluster (``dask scheduler`` and
  ``dask worker`` on the machines, each with lcw installed).

Each worker process keeps its walker and its controllers (:func:`lcw.controllers.shared_walker`,
:meth:`lcw.controllers.ControllerRef.spec`) for all the cases it runs. The cases go out in chunks,
several cases per task (:func:`chunk_size`), so that the cost per task is small beside the cases'
(``scripts/bench.py --sweeps`` measures it).

Faults (:func:`execute`): a case that raises gets a row with ``status`` "error" and the exception in
``fault``; one that runs past ``timeout`` seconds is stopped (:mod:`lcw.sweeps.timeouts`) and gets
"timeout"; the tasks of a worker that dies are run again on another worker (local workers: ``retries``
times; Dask: up to the scheduler's ``allowed-failures``, and ``retries`` more times for a task that raised
outside its cases), and if that fails too their cases get "lost". None of them stops the sweep;
:func:`summary` counts them.

Rows do not depend on the number of workers or on the order the cases finish in: a case's row is a function
of its parameters (seeds are parameters), and :meth:`Sweep.run` returns the rows in the order of its cases.
Only ``wall_time_s`` varies.

With a table path the rows are written as they come (at most every ``flush_seconds``, and at the end, also
after an interruption); with ``resume`` the cases whose rows are in the table already are not run again
(those of lost workers are).
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from lcw.errors import SweepError
from lcw.sweeps.cases import Case
from lcw.sweeps.local import LocalWorkers
from lcw.sweeps.progress import Progress
from lcw.sweeps.table import case_key, check_path, normalize, read_rows, revision, write_rows
from lcw.sweeps.timeouts import CaseTimeout, time_limit

if TYPE_CHECKING:
    from distributed import Client

FAULTS = ("error", "timeout", "lost")
"""The statuses of a case without a result."""


@dataclass(frozen=True)
class SweepOptions:
    """Where and how a sweep runs (module doc).

    Attributes:
        workers: worker processes, >= 1 (1: in this process; more: local processes, :mod:`lcw.sweeps.local`).
        scheduler: address of a running Dask scheduler (``tcp://HOST:PORT``); then ``workers`` is not used.
        timeout: wall-clock limit per case (s, > 0; inf: none).
        setup_timeout: wall-clock limit of a case's ``prepare()`` (s, > 0; inf: none), apart from
            ``timeout``: the first case of a worker builds what all its cases share, and whether a case
            times out must not depend on the worker it lands on.
        chunk: cases per Dask task (None: :func:`chunk_size`).
        retries: extra attempts of a task whose worker died (local workers) or that raised outside its
            cases (Dask), >= 0.
        table: the Parquet table of the rows (None: rows in memory only).
        resume: skip the cases already in ``table``.
        flush_seconds: shortest time between two writes of the table (s, >= 0).
        progress: show a progress bar (on a terminal).
    """

    workers: int = 1
    scheduler: str | None = None
    timeout: float = 600.0
    setup_timeout: float = 600.0
    chunk: int | None = None
    retries: int = 1
    table: Path | None = None
    resume: bool = False
    flush_seconds: float = 10.0
    progress: bool = True

    def __post_init__(self) -> None:
        if not (isinstance(self.workers, int) and self.workers >= 1):
            raise SweepError(f"workers must be an integer >= 1, got {self.workers!r}")
        if self.scheduler is not None and "://" not in self.scheduler:
            raise SweepError(f"scheduler must be an address like tcp://HOST:8786, got {self.scheduler!r}")
        for name in ("timeout", "setup_timeout"):
            value = getattr(self, name)
            if not (value > 0 and not math.isnan(value)):
                raise SweepError(f"{name} must be > 0 s (inf: none), got {value} s")
        if self.chunk is not None and not (isinstance(self.chunk, int) and self.chunk >= 1):
            raise SweepError(f"chunk must be an integer >= 1 case, got {self.chunk!r}")
        if not (isinstance(self.retries, int) and self.retries >= 0):
            raise SweepError(f"retries must be an integer >= 0, got {self.retries!r}")
        if self.table is not None:
            object.__setattr__(self, "table", check_path(self.table))
        if self.resume and self.table is None:
            raise SweepError("resume needs a table to resume from")
        if not self.flush_seconds >= 0:
            raise SweepError(f"flush_seconds must be >= 0 s, got {self.flush_seconds} s")

    @property
    def distributed(self) -> bool:
        """The cases run in other processes: local workers or Dask."""
        return self.scheduler is not None or self.workers > 1


# ---------------------------------------------------------------------------------------- one case
def _where(exc: BaseException) -> str:
    """The innermost frame of ``exc`` as ``file:line in function`` (lcw's files relative to the package)."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return ""
    f = frames[-1]
    name = f.filename.replace("\\", "/")
    name = "lcw/" + name.rsplit("/lcw/", 1)[1] if "/lcw/" in name else name.rsplit("/", 1)[-1]
    return f" (at {name}:{f.lineno} in {f.name})"


def _row(case: Case, params: dict, status: str, outcome: dict, fault: str | None, wall: float) -> dict:
    return {
        "kind": case.kind,
        "case_key": case_key(case.kind, params),
        **params,
        "status": status,
        **outcome,
        "fault": fault,
        "revision": revision(),
        "wall_time_s": wall,
    }


def fault_row(case: Case, status: str, fault: str) -> dict:
    """The row of a case without a result."""
    return _row(case, case.parameters(), status, {}, fault, math.nan)


def execute(case: Case, timeout: float | None = None, setup_timeout: float | None = None) -> dict:
    """Run one case: ``prepare()`` within ``setup_timeout`` seconds, then ``run()`` within ``timeout``
    seconds; its row (module doc). A case that raises or runs past a limit gets a fault row; nothing but an
    interrupt escapes."""
    params = case.parameters()
    t0, what, limit = math.nan, "its setup", None
    try:
        with time_limit(setup_timeout) as limit:
            case.prepare()
        t0, what = time.perf_counter(), "its run"
        with time_limit(timeout) as limit:
            outcome = dict(case.run())
        clash = [k for k in outcome if k in params and outcome[k] != params[k]]
        if clash or "status" not in outcome:
            raise SweepError(
                f"{case.kind} outcome: no 'status' or fields that differ from its parameters {clash}"
            )
        status, fault = outcome.pop("status"), None
    except (
        CaseTimeout,
        Exception,
    ) as exc:  # any error of a case is its outcome; after the limit, the limit's
        outcome, status = (
            {},
            "timeout" if isinstance(exc, CaseTimeout) or (limit and limit.expired) else "error",
        )
        if status == "timeout":
            assert limit is not None  # a timeout comes from the time limit of the block it ended
            fault = f"{what} took longer than the limit of {limit.seconds:g} s"
        else:
            fault = f"{type(exc).__name__}: {exc}{_where(exc)}"
    return _row(case, params, status, outcome, fault, time.perf_counter() - t0)


def run_chunk(cases: Sequence[Case], timeout: float | None, setup_timeout: float | None) -> list[dict]:
    """:func:`execute` for each case of one Dask task."""
    return [execute(c, timeout, setup_timeout) for c in cases]


def chunk_size(cases: int, workers: int) -> int:
    """Cases per task: about 8 tasks per worker thread (so that the load stays balanced and the progress
    moves), at most 16 cases (a lost worker loses little)."""
    return max(1, min(16, cases // (8 * max(workers, 1))))


def summary(rows: Sequence[dict]) -> str:
    """``N cases: n with a result, e errors, t timeouts, l lost``."""
    counts = {s: sum(1 for r in rows if r["status"] == s) for s in FAULTS}
    ok = len(rows) - sum(counts.values())
    parts = [f"{ok} with a result"] + [f"{n} {s}" for s, n in counts.items() if n]
    return f"{len(rows)} cases: " + ", ".join(parts)


def failures(rows: Sequence[dict]) -> list[dict]:
    """The rows without a result (status in :data:`FAULTS`)."""
    return [r for r in rows if r["status"] in FAULTS]


# ---------------------------------------------------------------------------------------- the sweep
class Sweep:
    """A place to run cases: this process, local worker processes or a scheduler (module doc). A context
    manager (``with Sweep(options) as sweep: rows = sweep.run(cases)``); :meth:`run` may be called several
    times, every row going to the one table."""

    def __init__(self, options: SweepOptions | None = None) -> None:
        self.options = options or SweepOptions()
        self.client: Client | None = None
        self.local: LocalWorkers | None = None
        self._rows: dict[str, dict] = {}
        self._written = -math.inf
        self._dirty = False
        self.resumed = 0
        o = self.options
        if o.resume and o.table is not None and o.table.exists():
            self._rows = {r["case_key"]: r for r in read_rows(o.table) if r["status"] != "lost"}

    def __enter__(self) -> Sweep:
        """Prepare the local workers or connect to the scheduler (once; entering again does nothing). Local
        workers start at the first :meth:`run`, from this process as it is then."""
        o = self.options
        if o.scheduler is not None and self.client is None:
            self._connect()
        elif o.scheduler is None and o.workers > 1 and self.local is None:
            self.local = LocalWorkers(o.workers, run_chunk, o.timeout, o.setup_timeout, o.retries)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        """Write the table and stop the local workers (a scheduler keeps running)."""
        self._flush(force=True)
        if self.client is not None:
            self.client.close()
            self.client = None
        if self.local is not None:
            self.local.close()
            self.local = None

    @property
    def threads(self) -> int:
        """Worker threads the cases run on (1 in this process)."""
        if self.local is not None:
            return self.local.workers
        if self.client is None:
            return 1
        return max(1, sum(self.client.nthreads().values()))

    def _connect(self) -> None:
        try:
            from distributed import Client
        except ImportError:
            raise SweepError("--scheduler needs dask.distributed: pip install 'dask[distributed]'") from None
        o = self.options
        try:
            self.client = Client(o.scheduler, timeout=30)
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"no Dask scheduler at {o.scheduler}: {exc}") from None
        if not self.client.nthreads():
            self.client.wait_for_workers(1, timeout=60)

    def _flush(self, force: bool = False) -> None:
        table = self.options.table
        if table is None or not self._dirty:
            return
        if force or time.monotonic() - self._written >= self.options.flush_seconds:
            write_rows(table, list(self._rows.values()))
            self._written, self._dirty = time.monotonic(), False

    def _store(self, rows: Sequence[dict]) -> None:
        for row in rows:
            self._rows[row["case_key"]] = row
        self._dirty = True
        self._flush()

    def run(self, cases: Sequence[Case], unit: str = "case") -> list[dict]:
        """The rows of ``cases``, in their order (normalized, :func:`lcw.sweeps.table.normalize`)."""
        keys = [case_key(c.kind, c.parameters()) for c in cases]
        todo = list({k: c for k, c in zip(keys, cases, strict=True) if k not in self._rows}.items())
        self.resumed += len(set(keys)) - len(todo)
        progress = Progress(len(todo), unit) if self.options.progress and todo else None
        try:
            if self.local is not None:
                self._run_locally(self.local, [c for _, c in todo], progress)
            elif self.client is None:
                for done, (_, case) in enumerate(todo, start=1):
                    self._store([execute(case, self.options.timeout, self.options.setup_timeout)])
                    if progress:
                        progress.update(done)
            else:
                self._run_on_dask(self.client, [c for _, c in todo], progress)
        finally:
            if progress:
                progress.close()
            # the table in a fixed order: rows of other sweeps, then these in the order of their cases
            mine = {k: self._rows[k] for k in keys if k in self._rows}
            self._rows = {**{k: r for k, r in self._rows.items() if k not in mine}, **mine}
            self._dirty = True
            self._flush(force=True)
        return normalize([self._rows[k] for k in keys])

    def _run_locally(self, local: LocalWorkers, cases: list[Case], progress: Progress | None) -> None:
        size = self.options.chunk or chunk_size(len(cases), local.workers)
        chunks = [cases[i : i + size] for i in range(0, len(cases), size)]
        finished = [0]

        def done(i: int, rows: list[dict]) -> None:
            self._store(rows)
            finished[0] += len(chunks[i])
            if progress:
                progress.update(finished[0])

        def lost(i: int, why: str) -> None:
            done(i, [fault_row(c, "lost", why) for c in chunks[i]])

        local.run(chunks, done, lost)

    def _run_on_dask(self, client: Client, cases: list[Case], progress: Progress | None) -> None:
        from distributed import as_completed

        o = self.options
        size = o.chunk or chunk_size(len(cases), self.threads)
        chunks = [cases[i : i + size] for i in range(0, len(cases), size)]
        futures = {
            client.submit(run_chunk, chunk, o.timeout, o.setup_timeout, pure=False, retries=o.retries): chunk
            for chunk in chunks
        }
        done = 0
        try:
            for future in as_completed(futures):
                chunk = futures[future]
                try:
                    rows = future.result()
                except Exception as exc:
                    rows = [fault_row(c, "lost", f"{type(exc).__name__}: {exc}") for c in chunk]
                self._store(rows)
                done += len(chunk)
                if progress:
                    progress.update(done)
        finally:
            client.cancel(list(futures))
