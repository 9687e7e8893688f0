"""The state a decision plans from: the measurement, or an estimate from the plan in force.

- :class:`MeasuredState`: the measured (q, dq), as eq. (20) is written.
- :class:`ReferenceLegs`: at a mid-step decision whose measured legs are within a threshold of the reference
  in force, the legs' state is the reference's (the tracker's PD removes the small difference), the torso
  the measured one: noise on the measured leg state then does not enter the plan. Larger errors (pushes)
  are planned from as measured.
- :class:`PredictedState`: against sensor noise (docs/disturbance-rejection.md), the state the plan in force
  predicts for now, S^(tau_k^i | tau_k^(i-1)) (legs on their reference, torso by eq. 18's prediction from the
  state the previous decision planned from; at the first decision of a step through the impact map at the
  actual impact time), moved toward the measurement by a gain times the innovation (measured minus predicted)
  of each sub-state whose innovation is within a threshold; a larger innovation (a push) is taken as measured.
  On the model's own orbit the prediction equals the measurement (to the prediction's accuracy), so the orbit
  and its multipliers do not change. With a ``bias_rate`` the torso innovation's running mean is learned as
  the prediction's bias and added to it (offset-free): a model error that the prediction does not know leaves
  a steady innovation, which would otherwise bias every state planned from.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.planning.tracking import TrackingLaw
from lcw.rhc.estimation.context import Estimate, EstimationContext
from lcw.rhc.records import Belief, Plan
from lcw.rhc.schedule import legs_off_reference

State = tuple[np.ndarray, np.ndarray]


def _check_threshold(owner: str, threshold: tuple[float, float]) -> None:
    if len(threshold) != 2 or not all(x > 0 and math.isfinite(x) for x in threshold):
        raise ControllerError(f"{owner}.threshold must be two numbers > 0 (rad, rad/s), got {threshold!r}")


@dataclass(frozen=True)
class MeasuredState:
    """Decisions plan from the measured state."""

    def estimate(
        self,
        *,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        impact: bool,
        plan: Plan | None,
        step: int,
        law: TrackingLaw | None,
        belief: Belief,
        context: EstimationContext,
    ) -> Estimate:
        """The state to plan from at t, given the measured (q, dq), and the belief (module doc)."""
        return q, dq, belief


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
        self,
        *,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        impact: bool,
        plan: Plan | None,
        step: int,
        law: TrackingLaw | None,
        belief: Belief,
        context: EstimationContext,
    ) -> Estimate:
        """The state to plan from at t, given the measured (q, dq), and the belief (module doc)."""
        if (
            impact
            or law is None
            or t >= law.reference.t_end
            or legs_off_reference(law, t, q, dq, self.threshold)
        ):
            return q, dq, belief
        z, v, _ = law.reference.evaluate(t)
        return np.array([z[0], z[1], q[2]]), np.array([v[0], v[1], dq[2]]), belief


@dataclass(frozen=True)
class PredictedState:
    """Decisions plan from the plan in force's prediction of the state, corrected by a fraction of the
    measured innovation (module doc).

    Attributes:
        gain: (S2 legs, S1 torso) fractions of the innovation taken, each in [0, 1] (dimensionless; 1: the
            measured sub-state; legs 0: the reference, which the tracker enforces).
        threshold: (rad, rad/s) an innovation above either, in a sub-state, is taken as measured.
        bias_rate: in [0, 1) (per decision): the torso prediction's bias is learned as the running mean of
            its innovation, ``b <- b + bias_rate (r - b)``, kept apart for mid-step decisions and step starts
            (:attr:`lcw.rhc.records.Belief.prediction_bias`), and the torso estimate is
            ``predicted + b + gain (r - b)``: offset-free, so that a model error the prediction does not know
            (a slope, a torso mass, before the model estimate has them) does not bias the state planned
            from. 0: no bias (the estimate then lags a biased prediction by (1 - gain) / gain intervals'
            drift).
    """

    gain: tuple[float, float] = (0.0, 0.3)
    threshold: tuple[float, float] = (0.01, 0.1)
    bias_rate: float = 0.0

    def __post_init__(self) -> None:
        if len(self.gain) != 2 or not all(0 <= x <= 1 for x in self.gain):
            raise ControllerError(f"PredictedState.gain must be two numbers in [0, 1], got {self.gain!r}")
        _check_threshold("PredictedState", self.threshold)
        if not (isinstance(self.bias_rate, (int, float)) and 0.0 <= self.bias_rate < 1.0):
            raise ControllerError(f"PredictedState.bias_rate must be in [0, 1), got {self.bias_rate!r}")

    def estimate(
        self,
        *,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        impact: bool,
        plan: Plan | None,
        step: int,
        law: TrackingLaw | None,
        belief: Belief,
        context: EstimationContext,
    ) -> Estimate:
        """The state to plan from at t, given the measured (q, dq), and the belief with the learned bias; for
        ``impact``, the post-impact state of the step starting at t (the prediction is then mapped through the
        impact map, eqs. 7-10)."""
        pred = predicted_state(t, plan, step, law, belief, context)
        if pred is None:
            return q, dq, belief
        if impact:
            imp = belief.predictor.impact(*pred)
            pred = (imp.q_plus, imp.dq_plus)
        qp, dqp = pred
        rq, rdq = q - qp, dq - dqp
        ez, ev = self.threshold
        out_q, out_dq = q.copy(), dq.copy()
        (legs, torso), bias = self.gain, belief.prediction_bias
        if np.max(np.abs(rq[:2])) <= ez and np.max(np.abs(rdq[:2])) <= ev:
            out_q[:2], out_dq[:2] = qp[:2] + legs * rq[:2], dqp[:2] + legs * rdq[:2]
        if abs(rq[2]) <= ez and abs(rdq[2]) <= ev:
            r = np.array([rq[2], rdq[2]])
            if self.bias_rate > 0.0:
                bias = np.zeros((2, 2)) if bias is None else bias.copy()
                bias[int(impact)] += self.bias_rate * (r - bias[int(impact)])
                b = bias[int(impact)]
            else:
                b = np.zeros(2)
            out_q[2], out_dq[2] = qp[2] + b[0] + torso * (r[0] - b[0]), dqp[2] + b[1] + torso * (r[1] - b[1])
        if bias is not belief.prediction_bias:
            belief = dataclasses.replace(belief, prediction_bias=bias)
        return out_q, out_dq, belief


def predicted_state(
    t: float,
    plan: Plan | None,
    step: int,
    law: TrackingLaw | None,
    belief: Belief,
    context: EstimationContext,
) -> State | None:
    """(q, dq) the plan in force predicts for time t of step ``step``: the legs on their reference (with its
    continuation past its end, :attr:`lcw.planning.TrackingSettings.end_fade`), the torso by the prediction
    of eq. (18) from the torso state the decision that made the plan started from (past the planned impact,
    extrapolated with the single-support torso acceleration at the end leg velocity held, or at the end
    acceleration with ``end_fade = inf``). None without such a plan."""
    if law is None or plan is None or plan.step != step:
        return None
    ref = plan.reference
    t_end = ref.t_end
    t_pred = min(t, t_end)
    if t_pred > plan.t:
        out = belief.predictor.torso_state_at(ref, plan.torso, plan.t, t_pred, belief.disturbance)
        if out is None:
            return None
        x3 = out
    else:
        x3 = plan.torso.copy()
    z, v, _ = law.reference_state(t)
    if t > t_end:
        ze, ve, ae = ref.evaluate(t_end)
        a_end = ae if math.isinf(context.tracking.end_fade) else np.zeros(2)
        dd3 = context.tracker.solve(np.array([*ze, x3[0]]), np.array([*ve, x3[1]]), a_end)[1]
        h = t - t_end
        x3 = np.array([x3[0] + x3[1] * h + 0.5 * dd3 * h * h, x3[1] + dd3 * h])
    return np.array([z[0], z[1], x3[0]]), np.array([v[0], v[1], x3[1]])
