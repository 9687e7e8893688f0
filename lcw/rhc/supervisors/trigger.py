"""Decisions between the decision instants, when the legs leave their reference (e.g. just after a push).

Both supervisors here check the leg tracking error of the plan in force every ``interval`` s between the
decision instants (:mod:`lcw.rhc.schedule`) and, when it exceeds ``threshold``, make the decision of a
decision instant at once, from the state estimate, reviewed by the other supervisors:

- :class:`EventTrigger` keeps it (event-triggered re-planning);
- :class:`PlanCheck` keeps it only if the plan in force is predicted to fall from the present state and the
  new decision found a physical plan; a decision that hands the step to a rescue
  (:class:`lcw.rhc.PathRescue`) starts the rescue from the state before it; any other is forgotten, so that
  noise, which also moves the legs off their reference, does not re-plan.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lcw.errors import check_fields
from lcw.planning.tracking import TrackingLaw
from lcw.rhc.schedule import legs_off_reference
from lcw.rhc.supervisors.base import Outcome, Planner, SupervisorBase, Watch


@dataclass(frozen=True)
class EventTrigger(SupervisorBase):
    """Event-triggered re-planning (module doc).

    Attributes:
        interval: the tracking error is checked every this many s since the step's start, > 0.
        threshold: (|z2 - z2_ref| in rad, |dz2 - dz2_ref| in rad/s), largest over the two legs; an error
            above either triggers a decision.
        min_remaining: no decision is triggered when less than this remains before the planned impact (s):
            a plan restarted at a disturbed (or noisy) state over a very short remaining time needs very
            large accelerations.
    """

    name: ClassVar[str] = "trigger"

    interval: float = 0.01
    threshold: tuple[float, float] = (0.01, 0.1)
    min_remaining: float = 0.1

    def __post_init__(self) -> None:
        t = self.threshold
        checks = {
            "interval": self.interval > 0 and math.isfinite(self.interval),
            "threshold": len(t) == 2 and all(x > 0 and math.isfinite(x) for x in t),
            "min_remaining": self.min_remaining >= 0 and math.isfinite(self.min_remaining),
        }
        check_fields(self, checks)

    def check_interval(self) -> float | None:
        """``interval``."""
        return self.interval

    def watch(self) -> Watch:
        """``threshold`` and ``min_remaining``: what :meth:`fires` asks (with a tracking law in force and no
        rescue)."""
        return Watch(self.threshold, self.min_remaining)

    def fires(self, t: float, eta: float, q: np.ndarray, dq: np.ndarray, law: TrackingLaw | None) -> bool:
        """A decision at t (remaining time eta, s) for the measured (q, dq) under the tracking ``law``."""
        return (
            law is not None
            and eta >= self.min_remaining
            and legs_off_reference(law, t, q, dq, self.threshold)
        )

    def early(self, rhc: Planner, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """The decision of a decision instant made now if the check fires at t, reviewed (None: it does not
        fire)."""
        s = rhc.state
        if s.rescue is not None or not self.fires(t, s.t_k + rhc.step_time - t, q, dq, s.law):
            return None
        state, request = rhc.request(s, t, q, dq, early=True)
        return rhc.review(rhc.decide(state, request))

    def between(self, rhc: Planner, *, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """The triggered decision, kept (logged in :attr:`lcw.rhc.RHCLog.triggered`)."""
        outcome = self.early(rhc, t, q, dq)
        if outcome is not None:
            rhc.log.triggered.append(t)
        return outcome


@dataclass(frozen=True)
class PlanCheck(EventTrigger):
    """The check of the plan in force after a push (module doc); its decisions, kept or not, are logged in
    :attr:`lcw.rhc.RHCLog.checks`, the kept ones in :attr:`lcw.rhc.RHCLog.triggered` too."""

    name: ClassVar[str] = "check"

    def between(self, rhc: Planner, *, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """The check's decision: kept, a rescue from the state before it, or forgotten (module doc)."""
        before = rhc.state
        outcome = self.early(rhc, t, q, dq)
        if outcome is None:
            return None
        record = outcome.record
        if record is None:
            return Outcome(outcome.request, before, before, None, kept=False)
        rhc.log.checks.append(record)
        if outcome.state.rescue is not None:
            return Outcome(outcome.request, before, before.rescued(outcome.state.rescue), record, kept=False)
        if not math.isfinite(record.initial_error) and not record.failed:
            rhc.log.triggered.append(t)
            return outcome
        return Outcome(outcome.request, before, before, record, kept=False)
