"""What the RHC plans with (section 5): the p-parameterized family of leg references S2_ref (eqs. 14-15),
their tracking by input-output linearization (eq. 11), and the torso prediction psi, psi+ under perfect
tracking (eqs. 16-19), one step or two steps ahead."""

from lcw.planning.horizon import HorizonPrediction, HorizonPredictor
from lcw.planning.prediction import (
    Prediction,
    PredictorSettings,
    TorsoPredictor,
    make_predictor,
)
from lcw.planning.reference import Reference, ReferenceFamily
from lcw.planning.tracking import Tracker, TrackingLaw, TrackingLimits, TrackingSettings

__all__ = [
    "HorizonPrediction",
    "HorizonPredictor",
    "Prediction",
    "PredictorSettings",
    "Reference",
    "ReferenceFamily",
    "TorsoPredictor",
    "Tracker",
    "TrackingLaw",
    "TrackingLimits",
    "TrackingSettings",
    "make_predictor",
]
