"""The state a decision plans from: the measurement, or an estimate from the plan in force.

- :class:`MeasuredState`: the measured (q, dq), as eq. (20) is written.
- :class:`ReferenceLegs`: at a mid-step decision whose measured legs are within a threshold of the reference
  in force, the legs' state is the reference's (the tracker's PD removes the small difference), the torso
  the measured one: noise on the measured leg state then does not enter the plan. Larger errors (pushes)
  are planned from as measured.
- :class:`PredictedState`: against sensor noise (docs/noise.md), the state the plan in force predicts for
  now, S^(tau_k^i | tau_k^(i-1)) (legs on their reference, torso by eq. 18's prediction from the state the
  previous decision planned from; at the first decision of a step through the impact map at the actual
  impact time), moved toward the measurement by a gain times the innovation (measured minus predicted) of
  each sub-state whose innovation is within a threshold; a larger innovation (a push) is taken as measured.
  On the model's own orbit the prediction equals the measurement (to the prediction's accuracy), so the
  orbit and its multipliers do not change.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lcw.errors import ControllerError
from lcw.planning.tracking import TrackingLaw
from lcw.rhc.records import Belief, Plan
from lcw.rhc.trigger import legs_off_reference

if TYPE_CHECKING:
    from lcw.rhc.estimation import EstimationContext

State = tuple[np.ndarray, np.ndarray]


def _check_threshold(owner: str, threshold: tuple[float, float]) -> None:
    if len(threshold) != 2 or not all(x > 0 and math.isfinite(x) for x in threshold):
        raise ControllerError(f"{owner}.threshold must be two numbers > 0 (rad, rad/s), got {threshold!r}")


@dataclass(frozen=True)
class MeasuredState:
    """Decisions plan from the measured state."""

    def estimate(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool, plan: Plan | None, step: int,
        law: TrackingLaw | None, belief: Belief, context: EstimationContext,
    ) -> State:  # fmt: skip
        """The state to plan from at t, given the measured (q, dq) (module doc)."""
        return q, dq


@dataclass(frozen=True)
class ReferenceLegs:
    """Mid-step decisions plan from the reference's leg state when the legs are within ``threshold`` of it
    (module doc).

    Attributes:
        threshold: (|z2 - z2_ref| in rad, |dz2 - dz2_ref| in rad/s), largest over the two legs.
    """

    threshold: tuple[float, float] = (0.01, 0.1)

    def __post_init__(self) -> None:
        _check_threshold("ReferenceLegs", self.threshold)

    def estimate(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool, plan: Plan | None, step: int,
        law: TrackingLaw | None, belief: Belief, context: EstimationContext,
    ) -> State:  # fmt: skip
        """The state to plan from at t, given the measured (q, dq) (module doc)."""
        if impact or law is None or t >= law.reference.t_end or legs_off_reference(law, t, q, dq, self.threshold):
            return q, dq
        z, v, _ = law.reference.evaluate(t)
        return np.array([z[0], z[1], q[2]]), np.array([v[0], v[1], dq[2]])


@dataclass(frozen=True)
class PredictedState:
    """Decisions plan from the plan in force's prediction of the state, corrected by a fraction of the
    measured innovation (module doc).

    Attributes:
        gain: (S2 legs, S1 torso) fractions of the innovation taken, each in [0, 1] (dimensionless; 1: the
            measured sub-state; legs 0: the reference, which the tracker enforces).
        threshold: (rad, rad/s) an innovation above either, in a sub-state, is taken as measured.
    """

    gain: tuple[float, float] = (0.0, 0.3)
    threshold: tuple[float, float] = (0.01, 0.1)

    def __post_init__(self) -> None:
        if len(self.gain) != 2 or not all(0 <= x <= 1 for x in self.gain):
            raise ControllerError(f"PredictedState.gain must be two numbers in [0, 1], got {self.gain!r}")
        _check_threshold("PredictedState", self.threshold)

    def estimate(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool, plan: Plan | None, step: int,
        law: TrackingLaw | None, belief: Belief, context: EstimationContext,
    ) -> State:  # fmt: skip
        """The state to plan from at t, given the measured (q, dq); for ``impact``, the post-impact state of
        the step starting at t (the prediction is then mapped through the impact map, eqs. 7-10)."""
        pred = predicted_state(t, plan, step, law, belief, context)
        if pred is None:
            return q, dq
        if impact:
            imp = belief.predictor.impact(*pred)
            pred = (imp.q_plus, imp.dq_plus)
        qp, dqp = pred
        rq, rdq = q - qp, dq - dqp
        ez, ev = self.threshold
        out_q, out_dq = q.copy(), dq.copy()
        for idx, gain in zip((slice(0, 2), slice(2, 3)), self.gain, strict=True):
            if np.max(np.abs(rq[idx])) <= ez and np.max(np.abs(rdq[idx])) <= ev:
                out_q[idx] = qp[idx] + gain * rq[idx]
                out_dq[idx] = dqp[idx] + gain * rdq[idx]
        return out_q, out_dq


def predicted_state(
    t: float, plan: Plan | None, step: int, law: TrackingLaw | None, belief: Belief, context: EstimationContext
) -> State | None:
    """(q, dq) the plan in force predicts for time t of step ``step``: the legs on their reference (with
    ``hold_end_velocity`` past its end), the torso by the prediction of eq. (18) from the torso state the
    decision that made the plan started from (past the planned impact, extrapolated with the
    single-support torso acceleration at the held leg velocity). None without such a plan."""
    if law is None or plan is None or plan.step != step:
        return None
    ref = plan.reference
    t_end = ref.t_end
    t_pred = min(t, t_end)
    if t_pred > plan.t:
        out = belief.predictor.torso_at(ref, plan.torso, plan.t, t_pred, belief.disturbance)
        if out is None:
            return None
        x3 = out[0]
    else:
        x3 = plan.torso.copy()
    z, v, _ = law.reference_state(t)
    if t > t_end:
        ze, ve, ae = ref.evaluate(t_end)
        a_end = np.zeros(2) if context.tracking.hold_end_velocity else ae
        dd3 = context.tracker.solve(np.array([*ze, x3[0]]), np.array([*ve, x3[1]]), a_end)[1]
        h = t - t_end
        x3 = np.array([x3[0] + x3[1] * h + 0.5 * dd3 * h * h, x3[1] + dd3 * h])
    return np.array([z[0], z[1], x3[0]]), np.array([v[0], v[1], x3[1]])
