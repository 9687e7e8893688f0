"""The disturbance observer: offset-free prediction (docs/estimation.md).

A constant disturbance torque delta (N m) on the unactuated row, ``a^T (M ddq + N + G) = delta``, stands for
what the controller's model misses in the angular-momentum balance about the stance foot (a torso-mass
error, a slope, an external torque on the torso); the predictions use it
(:meth:`lcw.planning.TorsoPredictor.predict`). At each mid-step decision the torso state the plan in force
predicts for now (re-predicted from the previous decision's planning torso state with the previous delta,
:meth:`lcw.planning.TorsoPredictor.torso_at`) is compared with the torso state planned from, and delta moves
by ``gain`` times the Gauss-Newton step of that discrepancy (least squares over q3, dq3 with the weights Q).
The first decision of a step (just after an impact, which the controller does not see coming) keeps delta;
delta is kept across impacts.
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
class DisturbanceObserver:
    """The disturbance observer (module doc), and the parts of the decision that use its estimate.

    Attributes:
        gain: fraction of the Gauss-Newton step taken per decision, in (0, 1].
        bound: |delta| <= this (N m), > 0.
        rate: largest change of delta at one decision (N m), > 0; inf: none. A push (a velocity jump) looks
            like a huge torque over one decision interval; this keeps the plans from reacting to it.
        median: delta moves toward the median of this interval's own estimate, the previous interval's and
            delta itself (before ``rate``): a push reads as one outlying interval and is ignored, a
            persistent torque (a slope) is taken after two intervals that agree, so the rate limit can be
            lifted (docs/disturbance-rejection.md).
        shifted_start: the first decision of a step starts Gauss-Newton from the candidate whose prediction
            stands with the smallest torso error among the warm start P and P + s g (s = 1, 1/2, 1/4), g the
            linear guess on the designed orbit for delta alone (the shift of the periodic plan that delta
            asks for; :meth:`lcw.rhc.guesses.StartingPoint.shifted`); the fallback first guess then
            includes delta too.
        slope_forces: read delta as a ground slope gamma (the tilted gravity's torque about the stance foot,
            ``delta = M g sin(gamma) y_c``): the stance-foot tangential force of the predictions, which a
            torque on the torso leaves unchanged, gets the slope's gravity component
            ``-M g sin(gamma) = -delta / y_c`` (N; y_c the centre-of-mass height at each sample, m) in the
            friction rows and the physical check (:class:`lcw.rhc.terms.ContactRows`).
        initial: the estimate before the first observation (N m), within ``bound`` (e.g. a known slope's
            torque).
    """

    name: ClassVar[str] = "disturbance"
    estimates: ClassVar[frozenset[str]] = frozenset({"disturbance"})

    gain: float = 1.0
    bound: float = 15.0
    rate: float = 0.5
    median: bool = False
    shifted_start: bool = False
    slope_forces: bool = False
    initial: float = 0.0

    def __post_init__(self) -> None:
        checks = {
            "gain": 0 < self.gain <= 1,
            "bound": self.bound > 0 and math.isfinite(self.bound),
            "rate": self.rate > 0,
            "initial": math.isfinite(self.initial) and abs(self.initial) <= self.bound,
        }
        check_fields(self, checks)

    def prepare(self, belief: Belief, context: EstimationContext) -> Belief:
        """The belief with the disturbance's ``initial`` estimate."""
        return dataclasses.replace(belief, disturbance=float(self.initial))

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
        """The belief after observing the torso state ``torso`` (rad, rad/s) at t of step ``step``."""
        if first or plan is None or plan.step != step:
            return belief
        d_prev = plan.belief.disturbance
        out = belief.predictor.torso_at(plan.reference, plan.torso, plan.t, t, d_prev)
        if out is None:
            return belief
        x_pred, J = out
        w = context.weights
        den = float(J @ (w * J))
        if not (den > 0.0 and math.isfinite(den)):
            return belief
        change = self.gain * (-float(J @ (w * (x_pred - torso))) / den)
        raw = belief.raw_disturbance
        if self.median:
            own = d_prev + change
            ref = d_prev if raw is None else raw
            change = float(np.median([own, ref, d_prev])) - d_prev
            raw = own
        change = min(max(change, -self.rate), self.rate)
        delta = float(np.clip(d_prev + change, -self.bound, self.bound))
        return dataclasses.replace(belief, disturbance=delta, raw_disturbance=raw)
