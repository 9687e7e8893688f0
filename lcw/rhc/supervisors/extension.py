"""A longer or shorter step when a mid-step decision finds no plan landing on the orbit
(:class:`StepExtension`).

The step's duration changes for the rest of the step (:attr:`lcw.rhc.RHCState.step_time`): its remaining
decision instants are those of the new duration's schedule, and the next step walks its planned duration
again.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import ClassVar

from lcw.errors import check_fields
from lcw.rhc.schedule import MAX_STEP_TIME
from lcw.rhc.supervisors.base import Outcome, Planner, SupervisorBase


@dataclass(frozen=True)
class StepExtension(SupervisorBase):
    """A longer or shorter step when a mid-step decision finds no plan landing on the orbit in the time left.

    A push backwards slows the walker: the legs must then reach the step end S2^f in the time left by
    accelerating, and the hips' reaction throws the torso back. When the plan of a mid-step decision fails or
    is predicted to miss the orbit by more than ``threshold``, the same decision is previewed with the step
    lasting ``extra`` s longer, each in turn, Gauss-Newton from p = 0 of the longer step (the step end S2^f
    and the target S1^f stay the orbit's, as with :meth:`lcw.rhc.RHCController.retime`); the first whose plan
    lands within ``tolerance`` is taken, else the one of least predicted error if it is below the plan's. A
    step's duration is changed at most once (after previews that all fail or do no better, the next decision
    tries again); the next step walks its planned duration again. The threshold sits above the predicted
    errors that sensor noise and model errors leave (up to 0.1 after a start on the wrong model), which the
    orbit's own duration corrects: a longer step there swings the foot lower for longer, and uphill it struck
    the ground early.

    The other way round, a torso falling forward (an unknown downhill slope: gravity tilted forward) is caught
    by stepping sooner: the step ``shorter`` s shorter is previewed first, in the same way, and kept only if
    its predicted error is below the plan's own, even a failed plan's (on an orbit whose plans fail by a
    narrow margin but land, a shorter step would leave the orbit), and only while at least ``min_remaining``
    s of the shorter step remain.

    Attributes:
        threshold: the predicted torso error (RMS over (q3, dq3), rad and rad/s) above which another step
            duration is tried, > 0.
        tolerance: the predicted torso error counted as landing, in (0, threshold].
        extra: the extensions tried, in this order (s), each in (0, 2].
        shorter: the shortenings tried before them, in this order (s), each in (0, 1); () for none.
        min_remaining: a shortening is not tried when less than this would remain of the shorter step
            (s), > 0.
    """

    name: ClassVar[str] = "extension"

    threshold: float = 0.3
    tolerance: float = 1e-2
    extra: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4)
    shorter: tuple[float, ...] = (0.1,)
    min_remaining: float = 0.1

    def __post_init__(self) -> None:
        def positive(v: object) -> bool:
            return isinstance(v, (int, float)) and math.isfinite(v) and v > 0

        e, c = self.extra, self.shorter
        check_fields(
            self,
            {
                "threshold": positive(self.threshold),
                "tolerance": positive(self.tolerance) and self.tolerance <= self.threshold,
                "extra": isinstance(e, tuple) and len(e) > 0 and all(positive(x) and x <= 2.0 for x in e),
                "shorter": isinstance(c, tuple) and all(positive(x) and x < 1.0 for x in c),
                "min_remaining": positive(self.min_remaining),
            },
        )

    def changes(self, remaining: float) -> list[float]:
        """The changes of the step's duration to preview (s, - shorter) with ``remaining`` s left of it."""
        return [-x for x in self.shorter if remaining - x >= self.min_remaining] + list(self.extra)

    def review(self, rhc: Planner, outcome: Outcome) -> Outcome:
        """The decision again with the step shortened or lengthened if its plan misses the orbit (class doc);
        the best preview replaces it (a shorter step only if it beats the plan's own predicted error). The
        record counts the QPs and the wall time of every preview."""
        record, before, request = outcome.record, outcome.before, outcome.request
        if record is None or request.first or before.step_time is not None or before.rescue is not None:
            return outcome
        if not (record.failed or record.predicted_error > self.threshold):
            return outcome
        wall0 = time.perf_counter()
        planned, solves = rhc.model.step_time, record.iterations
        best, best_error = None, math.inf if record.failed else record.predicted_error
        for change in self.changes(before.t_k + planned - request.t):
            if planned + change > MAX_STEP_TIME:
                continue
            trial = rhc.decide(dataclasses.replace(before, step_time=planned + change), request.as_preview())
            r = trial.record
            if r is None:
                continue  # a shorter step whose planned impact has passed
            solves += r.iterations
            bar = (
                min(best_error, record.predicted_error) if change < 0 else best_error
            )  # shorter: beat the plan
            if not r.failed and r.predicted_error < bar:
                best, best_error = trial, r.predicted_error
                if best_error <= self.tolerance:
                    break
        wall = record.wall_time + time.perf_counter() - wall0
        if best is None or best.record is None:
            return dataclasses.replace(
                outcome, record=dataclasses.replace(record, iterations=solves, wall_time=wall)
            )
        kept = dataclasses.replace(best.record, iterations=solves, wall_time=wall)
        return dataclasses.replace(outcome, state=best.state, record=kept)
