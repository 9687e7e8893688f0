"""The model estimate: the ground slope and the torso mass together, from the torso's motion.

A slope tilts gravity (a torque about the stance foot that hardly depends on the posture); a torso-mass error
changes the torso's weight and inertia (a torque that changes sign with the stance leg's angle, and the
impact). Both show in the torso state a decision measures against the state the plan in force predicted for
that instant, and one estimator separates them: at each mid-step decision the torso is re-predicted over the
elapsed interval, from the previous decision's planning torso state along the reference the legs tracked,
on the believed model and on the models with the slope and the torso mass moved by their ``fd_steps``
(forward differences: J = d(q3, dq3)/d(slope, MT); the estimate needs J to a few digits). The three torso
predictions run in one compiled call (:meth:`lcw.planning.prediction.CompiledPredictor.torso_states_at`, bit
for bit three calls of ``torso_at``), the one on the believed model with the plan's own predictor. The
estimate theta = (slope, MT) is the recursive Gauss-Newton (least-squares) step with exponential
forgetting::

    I <- memory I + J^T W J + (1 - memory) I0,        theta <- theta - I^-1 J^T W r

(r: predicted minus measured torso state; W: the weights Q; I0 = diag(prior)^-2, the information one step
of forgetting leaves), limited to ``rate`` per decision and to the bounds. The first decision of a step
keeps the estimate (an impact lies in between); it is kept across impacts. An interval whose own
Gauss-Newton step is beyond ``gate`` is not used: a push (a velocity jump) reads as a huge model error
over the one interval that contains it. An interval is used only once the next one confirms it
(``confirm``), and not when its plan started with the measured legs off the reference (``legs_gate``).

The predictions of the decision and the tracking's computed torque then run on the believed model (the
point-mass kernels carry the slope as tilted gravity, :class:`lcw.model.point_mass.PointMassModel`), so
both need the compiled backend.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import cached_property
from typing import ClassVar

import numpy as np

from lcw.errors import check_fields
from lcw.model.point_mass import TORSO, PointMassModel
from lcw.planning.prediction import CompiledPredictor
from lcw.rhc.estimation.context import EstimationContext, believed_predictor
from lcw.rhc.records import Belief, Plan, Touchdown


@dataclass(frozen=True)
class ModelEstimator:
    """The joint estimate of the ground slope and the torso mass (module doc).

    Attributes:
        slope_bound: |slope| <= this (rad), in (0, pi/8].
        mass_bounds: (low, high) relative to the model's MT, 0 < low <= 1 <= high < inf.
        rate: largest change of (slope, MT) at one decision (rad, kg), > 0 each.
        memory: forgetting factor in [0, 1) of the accumulated information.
        prior: (slope, MT) scales (rad, kg), > 0 each: I0 = diag(prior)^-2 keeps the information invertible
            when an interval tells nothing about one of them.
        gate: (rad, kg), > 0 each: an interval whose own Gauss-Newton step exceeds either is not used.
        fd_steps: forward-difference steps of the torso prediction in (slope, MT) (rad, kg), > 0 each.
        confirm: (ratio >= 1, floor > 0): an interval is used one decision late, and only if its weighted
            residual is at most ratio times the next interval's, or below floor (the residual's units; None:
            every interval at once, unconfirmed). A push is a velocity jump inside one interval: that
            interval's residual stands out and the next one, measured from after the push, does not repeat
            it; a slope or a mass error shows in every interval.
        legs_gate: (rad, rad/s), > 0 each, or None: an interval whose plan started with the measured legs
            farther than this from its reference (:attr:`lcw.rhc.records.Plan.legs_offset`) is not used, and
            neither is the unconfirmed interval before it. The torso is predicted with the legs on the
            reference from the interval's start; after a push the tracker pulls them back to it, and the
            torso's reaction to that reads as a model error over the next interval too, which would confirm
            the push's interval.
    """

    name: ClassVar[str] = "model"
    estimates: ClassVar[frozenset[str]] = frozenset({"slope", "torso_mass"})
    adapts_tracking: ClassVar[bool] = True

    slope_bound: float = 0.15
    mass_bounds: tuple[float, float] = (0.5, 2.0)
    rate: tuple[float, float] = (0.01, 0.5)
    memory: float = 0.9
    prior: tuple[float, float] = (0.5, 20.0)
    gate: tuple[float, float] = (0.1, 5.0)
    fd_steps: tuple[float, float] = (1e-4, 0.01)
    confirm: tuple[float, float] | None = (3.0, 1e-4)
    legs_gate: tuple[float, float] | None = (0.003, 0.03)

    def __post_init__(self) -> None:
        def pair(v: tuple[float, float]) -> bool:
            return len(v) == 2 and all(x > 0 and math.isfinite(x) for x in v)

        b = self.mass_bounds
        checks = {
            "slope_bound": 0 < self.slope_bound <= math.pi / 8,
            "mass_bounds": len(b) == 2 and 0 < b[0] <= 1 <= b[1] < math.inf,
            "rate": pair(self.rate),
            "memory": 0 <= self.memory < 1,
            "prior": pair(self.prior),
            "gate": pair(self.gate),
            "fd_steps": pair(self.fd_steps),
            "confirm": self.confirm is None or (pair(self.confirm) and self.confirm[0] >= 1),
            "legs_gate": self.legs_gate is None or pair(self.legs_gate),
        }
        check_fields(self, checks)

    def prepare(self, belief: Belief, context: EstimationContext) -> Belief:
        """The belief as it is; raises :class:`lcw.errors.ControllerError` without the compiled backend."""
        CompiledPredictor.require(context.predictor, "ModelEstimator")
        return belief

    @staticmethod
    def model_for(context: EstimationContext, slope: float, mass: float) -> PointMassModel:
        """The controller's point-mass model on the slope ``slope`` (rad) with the torso mass ``mass``
        (kg)."""
        base = CompiledPredictor.require(context.predictor, "ModelEstimator")
        return base.model.with_mass(TORSO, mass).with_slope(slope)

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
        """The belief after observing the torso state ``torso`` (rad, rad/s) at t of step ``step``; its
        predictor is on the believed slope and torso mass."""
        theta = np.array([belief.slope, belief.torso_mass])
        information, pending = belief.information, belief.pending
        if not first and plan is not None and plan.step == step and self._legs_off(plan):
            pending = None
        elif not first and plan is not None and plan.step == step:
            prev = np.array([plan.belief.slope, plan.belief.torso_mass])
            h = np.asarray(self.fd_steps, dtype=float)
            on_prev = believed_predictor(context, prev[0], prev[1], known=plan.belief.predictor)
            at = on_prev.model  # and with the slope, the torso mass moved by their fd_steps:
            models = (at, at.with_slope(prev[0] + h[0]), at.with_mass(TORSO, prev[1] + h[1]))
            base, *moved = on_prev.torso_states_at(
                models, plan.reference, plan.torso, plan.t, t, plan.belief.disturbance
            )
            if base is not None and all(x is not None for x in moved):
                J = np.column_stack([(moved[j] - base) / h[j] for j in range(2)])
                w = context.weights
                r = base - torso
                size = float(np.sqrt(r @ (w * r)))
                evidence = (J.T @ (w[:, None] * J), J.T @ (w * r), size, prev)
                if self.confirm is None:
                    theta, information = self._use(evidence, prev, information, context)
                else:
                    held, pending = pending, evidence
                    ratio, floor = self.confirm
                    if held is not None and held[2] <= max(ratio * size, floor):
                        theta, information = self._use(held, prev, information, context)
        slope, mass = float(theta[0]), float(theta[1])
        return dataclasses.replace(
            belief,
            slope=slope,
            torso_mass=mass,
            information=information,
            pending=pending,
            predictor=believed_predictor(context, slope, mass, known=belief.predictor),
        )

    def _legs_off(self, plan: Plan) -> bool:
        """The plan in force started with the measured legs beyond ``legs_gate`` of its reference."""
        gate = self.legs_gate
        return gate is not None and (plan.legs_offset[0] > gate[0] or plan.legs_offset[1] > gate[1])

    def _use(
        self,
        evidence: tuple[np.ndarray, np.ndarray, float, np.ndarray],
        prev: np.ndarray,
        information: np.ndarray | None,
        context: EstimationContext,
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """(slope, MT) and the information after one interval's ``evidence`` (J^T W J, J^T W r, |r|_W, the
        belief it was predicted on) from ``prev``; unchanged if the interval is gated out. The gradient is
        moved to ``prev`` along the interval's own linearization (r + J (prev - its belief))."""
        own, g, _, at_belief = evidence
        g = g + own @ (prev - at_belief)
        prior = self._prior_information
        own_step = np.linalg.solve(own + prior, g).tolist()
        if not all(abs(x) <= gate for x, gate in zip(own_step, self.gate, strict=True)):
            return prev, information
        past = prior if information is None else information
        information = self.memory * past + own + (1.0 - self.memory) * prior
        step = (-np.linalg.solve(information, g)).tolist()
        change = [_clip(c, -rate, rate) for c, rate in zip(step, self.rate, strict=True)]
        m0 = context.model_torso_mass
        lo, hi = self.mass_bounds
        theta = np.array(
            [
                _clip(float(prev[0] + change[0]), -self.slope_bound, self.slope_bound),
                _clip(float(prev[1] + change[1]), lo * m0, hi * m0),
            ]
        )
        return theta, information

    @cached_property
    def _prior_information(self) -> np.ndarray:
        """I0 = diag(prior)^-2 (module doc)."""
        return np.diag(1.0 / np.asarray(self.prior, dtype=float) ** 2)


def _clip(x: float, lo: float, hi: float) -> float:
    """x limited to [lo, hi] (NaN stays NaN, as with np.clip)."""
    return min(max(x, lo), hi)
