"""The RHC's estimators: of the state a decision plans from, and of the model it predicts with.

One interface each (:mod:`lcw.rhc.estimation.context`), one file per estimator:

- the state estimate (:class:`StateEstimator`, :attr:`lcw.rhc.RHCSettings.state`), in
  :mod:`lcw.rhc.estimation.state`: :class:`MeasuredState` (the paper's RHC), :class:`ReferenceLegs` and
  :class:`PredictedState`;
- the model estimates (:class:`ModelEstimate`, :attr:`lcw.rhc.RHCSettings.estimators`), which update the
  belief (:class:`lcw.rhc.Belief`): the disturbance observer (:mod:`lcw.rhc.estimation.disturbance`), the
  torso-mass estimate (:mod:`lcw.rhc.estimation.torso_mass`), the joint estimate of the slope and the
  torso mass (:mod:`lcw.rhc.estimation.model`), and the estimate of what an impact that lasts does to the
  torso (:mod:`lcw.rhc.estimation.impact`).

Estimators are frozen settings with no state of their own: what they remember between decisions is in the
belief and in the plan in force (:class:`lcw.rhc.records.Plan`: where and with what the last decision
planned).
"""

from lcw.rhc.estimation.context import (
    EstimationContext,
    ModelEstimate,
    StateEstimator,
    believed_predictor,
    capability,
)
from lcw.rhc.estimation.disturbance import DisturbanceObserver
from lcw.rhc.estimation.impact import ImpactEstimator, impact_target
from lcw.rhc.estimation.model import ModelEstimator
from lcw.rhc.estimation.state import MeasuredState, PredictedState, ReferenceLegs, predicted_state
from lcw.rhc.estimation.torso_mass import TorsoMassEstimator

__all__ = [
    "DisturbanceObserver",
    "EstimationContext",
    "ImpactEstimator",
    "MeasuredState",
    "ModelEstimate",
    "ModelEstimator",
    "PredictedState",
    "ReferenceLegs",
    "StateEstimator",
    "TorsoMassEstimator",
    "believed_predictor",
    "capability",
    "impact_target",
    "predicted_state",
]
