"""The rescue of a step that no plan saves: the orbit's virtual constraints take over until the impact.

The plans of eq. (14) move the legs on a time schedule and leave the torso to follow (eq. 18). After a large
forward push every such plan may let the torso fall: the leg motion that would hold it lies outside the
family. :class:`PathRescue` then hands the rest of the step to :class:`lcw.planning.virtual.PathLaw`: the
torso held on the orbit's lean and the swing leg on the orbit's path, both as functions of the stance angle
(the law of the HZD baseline, on the RHC's own orbit). It engages at a mid-step decision that finds

- the plan in force falling from the present state (its initial error infinite),
- no plan of its own that lands near the orbit (a failed decision, or a predicted error above ``miss``),
- and the walker with more energy than on the orbit at the same stance angle
  (:meth:`lcw.model.Walker.energy`): the law turns a surplus of energy into a faster, shorter step, so a
  walker slowed by a backward push is left to the plans (and their step extension,
  :class:`lcw.rhc.StepExtension`).

With a ``check``, the decision is also made at once when the legs leave their reference between decisions
(just after a push), so that the rescue starts within ``check.interval``. The next step starts with an
ordinary decision again, as a run does (no plan predicts it). The rescue is a law, not a plan: nothing
predicts that it keeps the walker within the friction cone; its torque saturates at the plans' bound
(``torque_limit``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from lcw.errors import ControllerError
from lcw.model.walker import Walker
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.rhc.records import DecisionRecord
from lcw.rhc.trigger import EventTrigger


@dataclass(frozen=True)
class PathRescue:
    """The orbit's virtual constraints for a step whose decisions find no plan (module doc).

    Attributes:
        miss: a decision that finds the plan in force falling also rescues when its own plan's predicted torso
            error (eq. 20's) exceeds this (rad, rad/s), > 0 (inf: only a failed decision rescues).
        frequency: natural frequency w of the outputs' critically damped error (rad/s), > 0.
        degree: polynomial degree of the orbit's path in the stance angle, an integer in [2, 12].
        torque_limit: saturation of |u_i| (N m), > 0 (inf: none, as the HZD baseline's default), or None: the
            plans' bound, :attr:`lcw.model.PhysicalLimits.u_max` of the controller's limits.
        check: also between decisions, when this trigger fires (the legs off their reference, e.g. just after a
            push), the scheduled decision is made at once: it rescues if it engages the rescue, replaces the
            plan in force if that plan falls from the present state and it found a physical one (counted in
            :attr:`lcw.rhc.RHCController.triggered`), and is forgotten otherwise, so that noise does not
            re-plan (None: only the decisions of the schedule, and of :attr:`lcw.rhc.RHCSettings.trigger`,
            may rescue).
    """

    miss: float = 0.5
    frequency: float = 15.0
    degree: int = 10
    torque_limit: float | None = None
    check: EventTrigger | None = None

    def __post_init__(self) -> None:
        checks = {
            "miss": isinstance(self.miss, (int, float)) and self.miss > 0.0,
            "frequency": isinstance(self.frequency, (int, float))
            and math.isfinite(self.frequency)
            and self.frequency > 0,
            "degree": isinstance(self.degree, int)
            and not isinstance(self.degree, bool)
            and 2 <= self.degree <= 12,
            "torque_limit": self.torque_limit is None
            or (isinstance(self.torque_limit, (int, float)) and self.torque_limit > 0),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(f"PathRescue.{name} out of range: {getattr(self, name)!r}")
        if not (self.check is None or isinstance(self.check, EventTrigger)):
            raise ControllerError(f"PathRescue.check must be an EventTrigger or None, got {self.check!r}")

    def engages(self, record: DecisionRecord, surplus: Callable[[], float]) -> bool:
        """The decision of ``record`` (mid-step) hands the step to the rescue: the plan in force falls, the
        decision finds no plan near the orbit, and the walker has more energy than the orbit at the same stance
        angle, ``surplus()`` > 0 J (called only when the first two hold)."""
        lost = not math.isfinite(record.initial_error) and (
            record.failed or record.predicted_error > self.miss
        )
        return lost and surplus() > 0.0

    def law(self, walker: Walker, path: OrbitPath, u_max: float) -> PathLaw:
        """The rescue's law on the controller's walker, for plans bounded by ``u_max`` (N m)."""
        limit = u_max if self.torque_limit is None else self.torque_limit
        return PathLaw(walker, path, self.frequency, None if math.isinf(limit) else limit)
