"""The local worker processes of a sweep (``SweepOptions(workers=N)``, N > 1, no scheduler).

:class:`LocalWorkers` runs the chunks of cases of a sweep on N processes of this machine, one chunk at a time
each, the next chunk to the first process that is free. On Linux the processes are forked from this one when
the sweep starts: they begin with what this process has imported and built (lcw's modules, the compiled
kernels, the walker and the controllers in the caches of :mod:`lcw.controllers`), so they start in
milliseconds and build nothing twice; elsewhere they are spawned and build their own. A process that dies
(killed, out of memory) is replaced; the chunk it was running is run again, up to ``retries`` times, then its
cases get "lost" rows.
"""

from __future__ import annotations

import gc
import multiprocessing
import multiprocessing.connection
import signal
import sys
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

from lcw.sweeps.cases import Case

Runner = Callable[[Sequence[Case], float | None, float | None], list[dict]]
"""What runs a chunk in a worker: ``(cases, timeout, setup_timeout) -> rows``
(:func:`lcw.sweeps.campaign.run_chunk`)."""


def _serve(conn: Any, run: Runner, timeout: float | None, setup_timeout: float | None) -> None:
    """A worker process: run the chunks it is sent (``None``: stop) and send back their rows."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # an interrupt is the sweep's: it stops the workers
    while True:
        chunk = conn.recv()
        if chunk is None:
            return
        conn.send(run(chunk, timeout, setup_timeout))


class _Process:
    """One worker process, its end of the pipe, and the chunk it runs (None: free)."""

    def __init__(self, context: Any, run: Runner, timeout: float | None, setup_timeout: float | None) -> None:
        self.conn, theirs = context.Pipe()
        self.process = context.Process(target=_serve, args=(theirs, run, timeout, setup_timeout), daemon=True)
        self.process.start()
        theirs.close()
        self.chunk: int | None = None


class LocalWorkers:
    """N worker processes for a sweep's chunks (module doc).

    Args:
        workers: processes, >= 2.
        run: what runs a chunk (:data:`Runner`; a module-level function, so that a spawned process finds it).
        timeout, setup_timeout: each case's limits (:func:`lcw.sweeps.campaign.execute`).
        retries: runs of a chunk again after its process died, >= 0.
    """

    def __init__(
        self, workers: int, run: Runner, timeout: float | None, setup_timeout: float | None, retries: int
    ) -> None:
        self.workers, self.retries, self.runner = workers, retries, run
        self.limits = (timeout, setup_timeout)
        method = "fork" if sys.platform.startswith("linux") else "spawn"
        self.context = multiprocessing.get_context(method)
        self.processes: list[_Process] = []

    def _start(self) -> _Process:
        p = _Process(self.context, self.runner, *self.limits)
        self.processes.append(p)
        return p

    def run(
        self,
        chunks: Sequence[Sequence[Case]],
        done: Callable[[int, list[dict]], None],
        lost: Callable[[int, str], None],
    ) -> None:
        """Run every chunk: ``done(i, rows)`` as chunk i's rows come back, ``lost(i, why)`` for a chunk whose
        process died more than ``retries`` times. The processes are started at the first call and kept."""
        queue = deque(range(len(chunks)))
        attempts = [0] * len(chunks)
        if len(self.processes) < min(self.workers, len(chunks)):
            gc.freeze()  # the forked processes' collector leaves this process's objects (and pages) alone
            try:
                while len(self.processes) < min(self.workers, len(chunks)):
                    self._start()
            finally:
                gc.unfreeze()
        for p in self.processes:
            if queue:
                p.chunk = queue.popleft()
                p.conn.send(chunks[p.chunk])
        while any(p.chunk is not None for p in self.processes):
            busy = [p for p in self.processes if p.chunk is not None]
            ready = multiprocessing.connection.wait(
                [p.conn for p in busy] + [p.process.sentinel for p in busy]
            )
            for p in busy:
                if p.conn in ready:
                    try:
                        rows = p.conn.recv()
                    except EOFError:  # it died as it answered
                        rows = None
                    if rows is not None:
                        done(p.chunk, rows)  # type: ignore[arg-type]
                        p.chunk = queue.popleft() if queue else None
                        if p.chunk is not None:
                            p.conn.send(chunks[p.chunk])
                        continue
                if p.conn in ready or p.process.sentinel in ready:  # the process died with its chunk
                    i = p.chunk
                    assert i is not None  # only busy processes are waited on
                    p.chunk = None
                    self._drop(p)
                    attempts[i] += 1
                    if attempts[i] > self.retries:
                        lost(
                            i, f"its worker process died (exit code {p.process.exitcode}) {attempts[i]} times"
                        )
                    else:
                        queue.appendleft(i)
                    if queue:
                        q = self._start()
                        q.chunk = queue.popleft()
                        q.conn.send(chunks[q.chunk])

    def _drop(self, p: _Process) -> None:
        p.process.join(timeout=1.0)
        p.conn.close()
        self.processes.remove(p)

    def close(self) -> None:
        """Stop the processes: the free ones finish, the busy ones (after an interrupt) are terminated."""
        for p in self.processes:
            try:
                if p.chunk is None:
                    p.conn.send(None)
                else:
                    p.process.terminate()
            except OSError:
                p.process.terminate()
        for p in list(self.processes):
            p.process.join(timeout=5.0)
            if p.process.is_alive():
                p.process.kill()
                p.process.join()
            p.conn.close()
        self.processes = []
