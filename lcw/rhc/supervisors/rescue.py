"""The rescue of a step that no plan saves: the orbit's virtual constraints take over until the impact.

The plans of eq. (14) move the legs on a time schedule and leave the torso to follow (eq. 18). After a large
forward push every such plan may let the torso fall: the leg motion that would hold it lies outside the
family. :class:`PathRescue` then hands the rest of the step to :class:`lcw.planning.virtual.PathLaw`: the
torso held on the orbit's lean and the swing leg on the orbit's path, both as functions of the stance angle
(the law of the HZD baseline, on the RHC's own orbit). It reviews every decision, the first of a step too,
and takes over when the decision finds

- the plan in force falling from the present state (its initial error infinite; at a step's first decision,
  the starting plan),
- no plan of its own that lands near the orbit (a failed decision, or a predicted error above ``miss``),
- and the walker with more energy than on the orbit at the same stance angle
  (:meth:`lcw.model.Walker.energy`): the law turns a surplus of energy into a faster, shorter step, so a
  walker slowed by a backward push is left to the plans (and their step extension,
  :class:`lcw.rhc.StepExtension`).

With a :class:`lcw.rhc.PlanCheck` the decision is also made at once when the legs leave their reference
between decision instants (just after a push), so that the rescue starts within the check's interval. The next
step starts with an ordinary decision again, as a run does (no plan predicts it), and the rescue takes that
step over too if its first decision finds no plan either (a rescued step may land far from the orbit, where
the plans' family has no motion that stands). The rescue is a law, not a plan: nothing predicts that it keeps
the walker within the friction cone, but where the RHC's tracking keeps the contact's limits
(:class:`lcw.planning.TrackingLimits`) the rescue's feedback is scaled to the same limits
(:class:`lcw.planning.virtual.PathLaw`); its torque saturates at the plans' bound (``torque_limit``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import ClassVar

from lcw.errors import check_fields
from lcw.model.walker import Walker
from lcw.planning.tracking import Tracker
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.rhc.records import DecisionRecord
from lcw.rhc.supervisors.base import Outcome, Planner, SupervisorBase


@dataclass(frozen=True)
class PathRescue(SupervisorBase):
    """The orbit's virtual constraints for a step whose decisions find no plan (module doc).

    Attributes:
        miss: a decision that finds the plan in force falling also rescues when its own plan's predicted torso
            error (eq. 20's) exceeds this (rad, rad/s), > 0 (inf: only a failed decision rescues).
        frequency: natural frequency w of the outputs' critically damped error (rad/s), > 0.
        degree: polynomial degree of the orbit's path in the stance angle, an integer in [2, 12].
        torque_limit: saturation of |u_i| (N m), > 0 (inf: none, as the HZD baseline's default), or None: the
            plans' bound, :attr:`lcw.model.PhysicalLimits.u_max` of the controller's limits.
    """

    name: ClassVar[str] = "rescue"

    miss: float = 0.5
    frequency: float = 15.0
    degree: int = 10
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        def number(x: object) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool)

        limit = self.torque_limit
        checks = {
            "miss": number(self.miss) and self.miss > 0.0,
            "frequency": number(self.frequency) and math.isfinite(self.frequency) and self.frequency > 0,
            "degree": isinstance(self.degree, int)
            and not isinstance(self.degree, bool)
            and 2 <= self.degree <= 12,
            "torque_limit": limit is None or (number(limit) and limit > 0),
        }
        check_fields(self, checks)

    def engages(self, record: DecisionRecord, surplus: Callable[[], float]) -> bool:
        """The decision of ``record`` hands the step to the rescue: the plan in force falls, the
        decision finds no plan near the orbit, and the walker has more energy than the orbit at the same
        stance angle, ``surplus()`` > 0 J (called only when the first two hold)."""
        lost = not math.isfinite(record.initial_error) and (
            record.failed or record.predicted_error > self.miss
        )
        return lost and surplus() > 0.0

    def law(self, walker: Walker, path: OrbitPath, u_max: float, contact: Tracker | None = None) -> PathLaw:
        """The rescue's law on the controller's walker, for plans bounded by ``u_max`` (N m), within the
        contact limits of the tracker ``contact`` if it has them (the RHC's own tracking's)."""
        limit = u_max if self.torque_limit is None else self.torque_limit
        return PathLaw(walker, path, self.frequency, None if math.isinf(limit) else limit, contact)

    def review(self, rhc: Planner, outcome: Outcome) -> Outcome:
        """The decision with the rest of its step handed to the rescue's law if it engages (module doc); the
        surplus is the measured state's."""
        record, model = outcome.record, rhc.model
        if record is None or outcome.state.rescue is not None:
            return outcome
        q, dq = outcome.request.measured
        if not self.engages(record, lambda: model.energy_surplus(q, dq, self.degree)):
            return outcome
        law = self.law(model.walker, model.orbit_path(self.degree), model.u_max, model.tracker)
        return dataclasses.replace(outcome, state=outcome.state.rescued(law))
