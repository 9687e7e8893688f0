"""A wall-clock limit for one case of a sweep, in whatever thread runs it.

:func:`time_limit` starts a timer; when it expires it raises :class:`CaseTimeout` in the thread that
entered the limit (CPython's ``PyThreadState_SetAsyncExc``). That works in the main process and in the
task threads of a Dask worker alike, and needs no hook in the simulator: the exception arrives at the next
Python instruction the thread executes, so it interrupts every loop of lcw's Python code, between two
integration segments, two decisions, two QP solves or two steps.

It cannot interrupt one call that never returns to Python: a single compiled (Numba) integration segment,
a single ProxSuite solve, a single Pinocchio call, ``time.sleep``. The exception is delivered when that
call returns. lcw's compiled loops all end (the integrator stops at its segment's end or at a step below
its floor), so a case is late by at most one such call. An extension that runs Python code on its way
(Numba's dispatcher does) may turn the exception into one of its own (a ``SystemError``): whatever a block
raises after its limit expired is the limit's, :attr:`Limit.expired` tells.

:class:`CaseTimeout` derives from ``BaseException``, so that a library's ``except Exception`` does not
take it for a failed step and go on.
"""

from __future__ import annotations

import ctypes
import math
import threading
from collections.abc import Iterator
from contextlib import contextmanager


class CaseTimeout(BaseException):
    """A case ran past its time limit (raised in its thread by :func:`time_limit`)."""


# two prototypes of one C function (own objects: the attribute of ctypes.pythonapi is shared)
_set_async_exc = ctypes.pythonapi["PyThreadState_SetAsyncExc"]
_set_async_exc.argtypes = (ctypes.c_ulong, ctypes.py_object)
_set_async_exc.restype = ctypes.c_int
_clear_async_exc = ctypes.pythonapi["PyThreadState_SetAsyncExc"]
_clear_async_exc.argtypes = (ctypes.c_ulong, ctypes.c_void_p)
_clear_async_exc.restype = ctypes.c_int


class Limit:
    """The state of one :func:`time_limit`: ``expired`` once its time is up."""

    def __init__(self, seconds: float | None) -> None:
        self.seconds = seconds
        self.expired = False


@contextmanager
def time_limit(seconds: float | None) -> Iterator[Limit]:
    """Raise :class:`CaseTimeout` in this thread if the block runs longer than ``seconds`` (None or inf: no
    limit); gives the block's :class:`Limit`. On leaving the block the timer is stopped and an exception it
    set but the thread had not yet received is withdrawn, so that nothing is raised after the block."""
    limit = Limit(seconds)
    if seconds is None or math.isinf(seconds):
        yield limit
        return
    if not seconds > 0:
        raise ValueError(f"a time limit must be > 0 s, got {seconds} s")
    thread = threading.get_ident()
    lock = threading.Lock()
    active = [True]

    def expire() -> None:
        with lock:
            if active[0]:
                limit.expired = True
                _set_async_exc(thread, CaseTimeout)

    timer = threading.Timer(seconds, expire)
    timer.daemon = True
    timer.start()
    try:
        yield limit
    finally:
        with lock:
            active[0] = False
            if limit.expired:
                _clear_async_exc(thread, None)  # withdraw it if it is still pending
        timer.cancel()
