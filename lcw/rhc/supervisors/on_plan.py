"""The stop of a mid-step decision that finds the walker on plan (:class:`OnPlan`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from lcw.errors import check_fields
from lcw.rhc.supervisors.base import SupervisorBase


@dataclass(frozen=True)
class OnPlan(SupervisorBase):
    """The stop of a mid-step decision that finds the walker where the plan in force expected it.

    That plan was its decision's optimum. With a torque-change or look-ahead term the optimum is not at zero
    torso error, and the error tolerance alone would re-solve the same trade at every decision instant. A
    mid-step decision stops as soon as its predicted torso error is at most ``ratio`` times the error the
    present step's last decision predicted plus ``slack``, if that error was at most ``ceiling``: on plan,
    it keeps the plan without a QP; a push, noise or a change of belief raises the error and it solves. The
    slack covers what the plan cannot predict on the orbit itself (the simulated walker against the RK4
    prediction: predicted errors of 1e-8 to 6e-8 where the plan predicted 1e-9). Far from the orbit (a
    planned error above ``ceiling``, e.g. after a push) every decision solves: there each decision's
    refinement speeds the return. Decisions made between instants and a supervisor's previews have no
    planned error to compare with: they solve to the solver's tolerance.

    Attributes:
        ratio: >= 1 (dimensionless).
        ceiling: the largest planned error that may be kept (the error's units: rad, rad/s weighted), > 0.
        slack: added to the bound (the error's units), >= 0.
    """

    name: ClassVar[str] = "on_plan"

    ratio: float = 1.01
    ceiling: float = 1e-3
    slack: float = 1e-7

    def __post_init__(self) -> None:
        checks = {
            "ratio": self.ratio >= 1 and math.isfinite(self.ratio),
            "ceiling": self.ceiling > 0 and math.isfinite(self.ceiling),
            "slack": self.slack >= 0 and math.isfinite(self.slack),
        }
        check_fields(self, checks)

    def bound(self, planned: float) -> float:
        """The stop for the error ``planned`` by the plan in force (0: none)."""
        if not (math.isfinite(planned) and planned <= self.ceiling):
            return 0.0
        return self.ratio * planned + self.slack

    def stop_error(self, *, first: bool, planned: float | None) -> float | None:
        """:meth:`bound` for a mid-step decision with a planned error; no say otherwise."""
        return None if first or planned is None else self.bound(planned)
