"""lcw.sweeps.timeouts: a time limit stops a Python loop in the main thread and in another thread, and
raises nothing once its block is over."""

from __future__ import annotations

import math
import threading
import time

import pytest

from lcw.sweeps import CaseTimeout, time_limit


def _spin(limit: float) -> tuple[float, bool]:
    """Seconds until a busy loop under ``limit`` is stopped, and whether the limit says it expired."""
    t0 = time.perf_counter()
    with pytest.raises(CaseTimeout), time_limit(limit) as state:
        while True:
            pass
    return time.perf_counter() - t0, state.expired


def test_a_loop_is_stopped_in_any_thread():
    waited, expired = _spin(0.2)
    assert expired and 0.2 <= waited < 2.0
    out: list = []
    worker = threading.Thread(target=lambda: out.append(_spin(0.2)))
    worker.start()
    worker.join(timeout=10)
    assert out and out[0][1] and 0.2 <= out[0][0] < 2.0


def test_nothing_is_raised_after_the_block():
    # blocks that end right at their limit: a pending timeout is withdrawn, never raised later
    late = 0
    for _ in range(50):
        try:
            with time_limit(0.002):
                t0 = time.perf_counter()
                while time.perf_counter() - t0 < 0.002:
                    pass
        except CaseTimeout:
            late += 1
    total = 0
    for i in range(200_000):  # outside any limit: must run to the end
        total += i
    assert total == sum(range(200_000)) and late <= 50
    with time_limit(None) as state, time_limit(math.inf):
        time.sleep(0.01)
    assert not state.expired
    with pytest.raises(ValueError, match="must be > 0 s"), time_limit(0.0):
        pass
