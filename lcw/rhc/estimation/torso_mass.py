"""The torso-mass estimate: adaptive prediction (docs/estimation.md).

The dynamics are linear in the point masses, and the torso mass MT is the one a user most often gets wrong.
At each mid-step decision the torso is re-predicted from the previous decision's planning torso state over
the elapsed interval with the estimate and with the estimate +/- ``fd_step`` (central difference), and MT
moves by ``gain`` times the Gauss-Newton step of the (q3, dq3) discrepancy (recursive least squares with the
weights Q), limited to ``rate`` per decision and to ``bounds``; the decision's predictions (and their impact
maps) then use the estimate. The first decision of a step keeps it; it is kept across impacts. Needs the
compiled prediction backend (the estimate changes the point-mass model the predictions run on).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lcw.errors import check_fields
from lcw.model.point_mass import TORSO
from lcw.planning.prediction import CompiledPredictor
from lcw.rhc.estimation.context import EstimationContext
from lcw.rhc.records import Belief, Plan, Touchdown


@dataclass(frozen=True)
class TorsoMassEstimator:
    """The torso-mass estimate (module doc).

    Attributes:
        bounds: (low, high) relative to the model's MT: low MT_model <= MT <= high MT_model,
            0 < low <= 1 <= high < inf (dimensionless).
        rate: largest change of the estimate at one decision (kg), > 0; inf: none.
        gain: fraction of the Gauss-Newton step taken per decision, in (0, 1].
        fd_step: central-difference step of the torso-prediction derivative in MT (kg), > 0.
        memory: forgetting factor lambda in [0, 1) of the accumulated information ``I <- lambda I + J^T W J``
            (recursive least squares over the past intervals, which weighs each interval by how much it
            tells about MT); 0: the Gauss-Newton step of the last interval alone (noisier).
        gate: an interval whose own Gauss-Newton step ``|J^T W r| / (J^T W J)`` exceeds this (kg) is not used
            (a push, a velocity jump, reads as a huge mass error over one interval: measured +24 kg for a
            3.5 N s hip push); inf: none.
        adapt_tracking: the leg tracking's computed torque also uses the estimated point-mass model (the
            tracking law then has only its compiled form, :class:`lcw.planning.TrackingLaw`).
    """

    name: ClassVar[str] = "torso_mass"
    estimates: ClassVar[frozenset[str]] = frozenset({"torso_mass"})

    bounds: tuple[float, float] = (0.5, 2.0)
    rate: float = 0.5
    gain: float = 1.0
    fd_step: float = 0.01
    memory: float = 0.9
    gate: float = 5.0
    adapt_tracking: bool = False

    def __post_init__(self) -> None:
        b = self.bounds
        checks = {
            "bounds": len(b) == 2 and 0 < b[0] <= 1 <= b[1] < math.inf,
            "rate": self.rate > 0,
            "gain": 0 < self.gain <= 1,
            "fd_step": self.fd_step > 0 and math.isfinite(self.fd_step),
            "memory": 0 <= self.memory < 1,
            "gate": self.gate > 0,
        }
        check_fields(self, checks)

    @property
    def adapts_tracking(self) -> bool:
        """``adapt_tracking``."""
        return self.adapt_tracking

    def prepare(self, belief: Belief, context: EstimationContext) -> Belief:
        """The belief as it is; raises :class:`lcw.errors.ControllerError` without the compiled backend."""
        CompiledPredictor.require(context.predictor, "TorsoMassEstimator")
        return belief

    @staticmethod
    def predictor_for(context: EstimationContext, mass: float) -> CompiledPredictor:
        """The predictor on the controller's point-mass model with the torso mass ``mass`` (kg)."""
        base = CompiledPredictor.require(context.predictor, "TorsoMassEstimator")
        return base.with_model(base.model.with_mass(TORSO, mass))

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
        predictor is on the estimated torso mass."""
        mass, information = belief.torso_mass, belief.mass_information
        if not first and plan is not None and plan.step == step:
            m_prev, d_prev = plan.belief.torso_mass, plan.belief.disturbance
            h = self.fd_step
            outs = [
                self.predictor_for(context, m).torso_at(plan.reference, plan.torso, plan.t, t, d_prev)
                for m in (m_prev, m_prev + h, m_prev - h)
            ]
            states = [o[0] for o in outs if o is not None]
            if len(states) == len(outs):
                x0, xp, xm = states
                J = (xp - xm) / (2.0 * h)
                w = context.weights
                info = float(J @ (w * J))
                den = self.memory * information + info
                g = float(J @ (w * (x0 - torso)))
                if den > 0.0 and math.isfinite(den) and abs(g) <= self.gate * info:
                    information = den
                    change = self.gain * (-g / den)
                    change = min(max(change, -self.rate), self.rate)
                    m0 = context.model_torso_mass
                    lo, hi = self.bounds
                    mass = float(np.clip(m_prev + change, lo * m0, hi * m0))
        return dataclasses.replace(
            belief, torso_mass=mass, mass_information=information, predictor=self.predictor_for(context, mass)
        )
