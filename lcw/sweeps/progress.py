"""A progress bar for the scripts and the sweeps: one line on stderr, on a terminal only."""

from __future__ import annotations

import sys
import time


class Progress:
    """A one-line progress bar on stderr for ``total`` units of work (only on a terminal: logs get the
    scripts' own lines)."""

    def __init__(self, total: int, unit: str = "step") -> None:
        self.total, self.unit, self.clock = total, unit, time.perf_counter
        self.t0 = self.clock()
        self.stream = sys.stderr
        self.enabled = self.stream.isatty()

    def update(self, done: int) -> None:
        """Show ``done`` of ``total``."""
        if not self.enabled:
            return
        elapsed = self.clock() - self.t0
        eta = elapsed / done * (self.total - done) if done else float("nan")
        bar = "#" * int(30 * done / self.total)
        self.stream.write(
            f"\r[{bar:<30}] {self.unit} {done}/{self.total}, {elapsed:5.1f} s, ETA {eta:5.1f} s "
        )
        self.stream.flush()

    def close(self) -> None:
        """Clear the line."""
        if self.enabled:
            self.stream.write("\r" + " " * 80 + "\r")
            self.stream.flush()
