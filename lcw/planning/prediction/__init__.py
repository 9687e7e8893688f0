"""The torso prediction psi, psi+ of eqs. (16)-(19) with its forward sensitivities, behind one interface
(:class:`TorsoPredictor`) with two backends: Pinocchio (the reference implementation) and compiled."""

from __future__ import annotations

from lcw.errors import ModelError
from lcw.model.point_mass import point_mass_model
from lcw.model.walker import Walker
from lcw.planning.prediction.base import BACKENDS, Prediction, PredictorSettings, TorsoPredictor
from lcw.planning.prediction.compiled import CompiledPredictor
from lcw.planning.prediction.pinocchio import PinocchioPredictor


def make_predictor(walker: Walker, settings: PredictorSettings | None = None) -> TorsoPredictor:
    """The predictor of ``settings.backend`` on ``walker``: the compiled backend on the walker's point-mass
    model when it reproduces Pinocchio on this walker (``"auto"``, ``"compiled"``), else the Pinocchio one
    (``"auto"``, ``"pinocchio"``). ``"compiled"`` on a walker that is not a point-mass walker raises
    :class:`lcw.errors.ModelError` with the reason.

    The chosen predictor's ``backend_reason`` says why the compiled backend is not in use (empty when it is).
    """
    settings = settings or PredictorSettings()
    reason = "backend 'pinocchio' requested"
    if settings.backend != "pinocchio":
        model, reason = point_mass_model(walker)
        if model is not None:
            predictor: TorsoPredictor = CompiledPredictor(model, settings)
            predictor.backend_reason = ""
            return predictor
        if settings.backend == "compiled":
            raise ModelError(f"the compiled prediction backend cannot be used: {reason}")
    predictor = PinocchioPredictor(walker, settings)
    predictor.backend_reason = reason
    return predictor


__all__ = [
    "BACKENDS",
    "CompiledPredictor",
    "PinocchioPredictor",
    "Prediction",
    "PredictorSettings",
    "TorsoPredictor",
    "make_predictor",
]
