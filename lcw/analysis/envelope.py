"""The push envelope: the largest impulse recovered at each phase of a step, by the rule of a sound push
benchmark, and the smallest of them over the phases.

Impulses are sampled on a grid ``I_k = k * resolution`` (N s, k = 1, 2, ..., up to ``max_impulse``). A
phase's figure is the largest ``I_k`` such that **every** impulse of the grid up to ``I_k`` is recovered at
that phase: a success above a failure is not a figure, so the figure needs no assumption that recovery is
monotone in the impulse (which a bisection, :func:`lcw.analysis.recovery.largest_push`, has to make). A
direction's figure is the minimum of its phases' figures.

:func:`scan_envelope` finds them with every phase scanned upward in lockstep, level by level, each phase
stopped at its own first failure. With ``stop_at_minimum`` every phase stops at the smallest first failure
found so far: the minimum over the phases is then exact, and the figure of a phase that had not failed by then
is a lower bound (:attr:`PhaseFigure.exact` False). No level is skipped: a grid point that is not run could
hide the failure that sets the figure, so a bisection is never sound under this rule. The scan is generic: the
caller's ``recovered(phase, impulse)`` runs the walk (and may keep its runs, e.g. to judge the same walk
within and without a torque limit).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from lcw.errors import DisturbanceError


@dataclass(frozen=True)
class PhaseFigure:
    """The figure of one phase.

    Attributes:
        phase: the phase's index in the scan.
        value: the largest grid impulse (N s) with every grid impulse up to it recovered (0.0 when the first
            one fails).
        exact: False when the scan stopped this phase before it failed (``stop_at_minimum``): ``value`` is
            then a lower bound. A phase that recovered every impulse up to ``max_impulse`` is exact, at it.
        failed_at: the first grid impulse (N s) not recovered, or None.
        runs: the walks run at this phase.
    """

    phase: int
    value: float
    exact: bool
    failed_at: float | None
    runs: int

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "value_Ns": self.value,
            "exact": self.exact,
            "failed_at_Ns": self.failed_at,
            "runs": self.runs,
        }


def grid_levels(resolution: float, max_impulse: float) -> int:
    """The number of grid impulses ``k * resolution <= max_impulse`` (N s), >= 1. Raises
    :class:`lcw.errors.DisturbanceError` naming the field for a resolution or maximum <= 0 or not finite,
    or a maximum below the resolution."""
    for name, value in (("resolution", resolution), ("max_impulse", max_impulse)):
        if not (math.isfinite(value) and value > 0.0):
            raise DisturbanceError(f"the push grid's {name} must be > 0 N s, got {value!r}", name)
    if max_impulse < resolution * (1.0 - 1e-12):
        raise DisturbanceError(
            f"the push grid's max_impulse {max_impulse:g} N s is below its resolution {resolution:g} N s",
            "max_impulse",
        )
    return int(math.floor(max_impulse / resolution + 1e-9))


def scan_envelope(
    recovered: Callable[[int, float], bool],
    phases: int,
    resolution: float,
    max_impulse: float,
    *,
    stop_at_minimum: bool = False,
) -> list[PhaseFigure]:
    """The figure of each of ``phases`` phases (module doc): ``recovered(phase, impulse)`` says whether the
    walk pushed with ``impulse`` N s at that phase recovers. Levels are run in lockstep (every active phase
    at ``resolution``, then at ``2 resolution``, ...); a phase stops at its first failure, and with
    ``stop_at_minimum`` every phase stops once a level has failed somewhere (the phases at that level are
    all run, so every phase that attains the minimum is known)."""
    if not (isinstance(phases, int) and phases >= 1):
        raise DisturbanceError(f"the push envelope needs at least one phase, got {phases!r}", "phases")
    levels = grid_levels(resolution, max_impulse)
    passed = [0] * phases  # the highest level recovered so far, every level below it recovered
    failed: list[int | None] = [None] * phases
    stopped = [False] * phases
    for k in range(1, levels + 1):
        active = [i for i in range(phases) if failed[i] is None and not stopped[i]]
        if not active:
            break
        for i in active:
            if recovered(i, k * resolution):
                passed[i] = k
            else:
                failed[i] = k
        if stop_at_minimum and any(failed[i] is not None for i in active):
            for i in range(phases):
                stopped[i] = failed[i] is None and passed[i] < levels
            break
    out = []
    for i in range(phases):
        first = failed[i]
        at = None if first is None else first * resolution
        runs = passed[i] + (first is not None)
        out.append(PhaseFigure(i, passed[i] * resolution, not stopped[i], at, runs))
    return out


def envelope_minimum(figures: Sequence[PhaseFigure]) -> PhaseFigure:
    """The phase with the smallest figure (the first of equal ones): the direction's figure."""
    if not figures:
        raise DisturbanceError("an envelope of no phases has no minimum", "phases")
    return min(figures, key=lambda f: (f.value, f.phase))
