"""The RHC's estimators: of the state a decision plans from, and of the model it predicts with.

One interface each, one file per estimator:

- the state estimate (:mod:`lcw.rhc.estimation.state`): :class:`MeasuredState` (the paper's RHC),
  :class:`ReferenceLegs` and :class:`PredictedState`, each with
  ``estimate(t, q, dq, impact, plan, step, law, belief, context) -> (q, dq, belief)`` (the belief keeps what
  the estimate learns of its own prediction);
- the model belief (:class:`lcw.rhc.records.Belief`): the disturbance observer
  (:mod:`lcw.rhc.estimation.disturbance`), the torso-mass estimate (:mod:`lcw.rhc.estimation.torso_mass`)
  and the joint estimate of the slope and the torso mass (:mod:`lcw.rhc.estimation.model`), each with
  ``update(belief, plan, step, t, torso, first, context) -> Belief``.

Estimators are frozen settings with no state of their own: what they remember between decisions is in the
belief and in the plan in force (:class:`lcw.rhc.records.Plan`: where and with what the last decision
planned).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from lcw.planning.prediction import TorsoPredictor
from lcw.planning.tracking import Tracker, TrackingSettings
from lcw.rhc.estimation.disturbance import DisturbanceObserver
from lcw.rhc.estimation.model import ModelEstimator
from lcw.rhc.estimation.state import MeasuredState, PredictedState, ReferenceLegs
from lcw.rhc.estimation.torso_mass import TorsoMassEstimator


@dataclass(frozen=True)
class EstimationContext:
    """What the estimators know of the controller (fixed for its lifetime).

    Attributes:
        weights: the diagonal of Q (the weights of the q3 and dq3 errors).
        predictor: the one-step prediction on the controller's own model.
        tracker: the leg tracking on the controller's Pinocchio model; tracking: its settings.
        model_torso_mass: the torso mass of the controller's model (kg).
    """

    weights: np.ndarray
    predictor: TorsoPredictor
    tracker: Tracker
    tracking: TrackingSettings
    model_torso_mass: float


__all__ = [
    "DisturbanceObserver",
    "EstimationContext",
    "MeasuredState",
    "ModelEstimator",
    "PredictedState",
    "ReferenceLegs",
    "TorsoMassEstimator",
]
