"""The impact estimate: what an impact that lasts does to the torso, learned from the measured touchdowns.

lcw's model makes the impact instantaneous (eqs. 7-10): the plan's step ends at its pre-impact state and the
next step starts at the impact map's post-impact state. An engine with compliant contacts (MuJoCo's) has an
impact that lasts 40-50 ms; the next step starts at its end, with the torso where the hip motors and the
soft ground took it meanwhile, while the legs turned little. A plan that lands the rigid impact map on S1^f
then starts every step off the orbit by about the same amount.

At the first decision of a step that started after such an impact (:class:`lcw.rhc.records.Touchdown`), the
estimate compares the measured torso state with what the plan in force predicted just after its impact (psi+,
eq. 19), moved on along the orbit aimed at by as far as the landing leg turned in the impact
(:attr:`lcw.rhc.records.Touchdown.advance`): the residual is what the rigid map and the last interval's
prediction miss. The offset is its running mean, ``b <- b + rate (r - b)``, limited to ``bound`` (a larger
offset asks each step for a pre-impact torso farther from the orbit's than the torque and friction bounds
leave room for); the decisions then aim their psi+ at S1^f - b (:meth:`lcw.rhc.RHCModel.problem`), so that the
impact's end lands on the orbit at the stance angle where it ends. On lcw's engine no impact lasts, nothing is
learned and the decisions aim at S1^f.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lcw.errors import check_fields
from lcw.rhc.estimation.context import EstimationContext
from lcw.rhc.records import Belief, Plan, Touchdown


@dataclass(frozen=True)
class ImpactEstimator:
    """The impact estimate (module doc).

    Attributes:
        rate: fraction of the residual learned per impact, in (0, 1] (dimensionless).
        bound: (rad, rad/s), > 0 each: the offset's q3 and dq3 are held within +-bound. On MuJoCo's default
            contact the nominal walk learns about (0.05, 0.2), at the bound; wider bounds and faster rates
            made the disturbed walks there (a heavier torso, sensor noise) slip sooner
            (docs/concepts/engines.md).
    """

    name: ClassVar[str] = "impact"
    estimates: ClassVar[frozenset[str]] = frozenset({"impact"})

    rate: float = 0.1
    bound: tuple[float, float] = (0.05, 0.2)

    def __post_init__(self) -> None:
        b = self.bound
        checks = {
            "rate": isinstance(self.rate, (int, float)) and 0.0 < self.rate <= 1.0,
            "bound": isinstance(b, (tuple, list))
            and len(b) == 2
            and all(isinstance(x, (int, float)) and x > 0 and math.isfinite(x) for x in b),
        }
        check_fields(self, checks)

    def prepare(self, belief: Belief, context: EstimationContext) -> Belief:
        """The belief as it is (nothing learned yet)."""
        return belief

    def update(
        self,
        belief: Belief,
        *,
        plan: Plan | None,
        step: int,
        t: float,
        torso: np.ndarray,
        first: bool,
        context: EstimationContext,
        touchdown: Touchdown | None = None,
    ) -> Belief:
        """The belief after the first decision of a step that started after an impact that lasted
        (``touchdown``, with the torso state measured at its end) and the plan of the step that ended
        (``plan``); unchanged at any other decision."""
        if not first or touchdown is None or plan is None or plan.step != step - 1:
            return belief
        predicted = plan.prediction.torso_plus[0] + touchdown.advance
        b = np.zeros(2) if belief.impact_offset is None else belief.impact_offset
        r = touchdown.torso - predicted
        learned = b + self.rate * (r - b)
        limit = np.asarray(self.bound, dtype=float)
        return dataclasses.replace(belief, impact_offset=np.clip(learned, -limit, limit))


def impact_target(target: np.ndarray, belief: Belief) -> np.ndarray:
    """The psi+ a decision aims at for the orbit's S1^f ``target`` (rad, rad/s): S1^f less the learned impact
    offset (:class:`ImpactEstimator`), S1^f itself without one."""
    offset = belief.impact_offset
    return target if offset is None else np.asarray(target, dtype=float) - offset
