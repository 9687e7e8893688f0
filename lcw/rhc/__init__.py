"""The receding-horizon controller of section 5 (eqs. 11-20), a wiring of composable parts.

- :class:`RHCSettings` (:mod:`lcw.rhc.settings`): the core fields, one part per slot and four lists of
  parts: the objective and constraint terms of the decision problem, the model estimates, the supervisors;
  :meth:`RHCSettings.paper` and :meth:`RHCSettings.recommended`; written to and read from TOML by
  :mod:`lcw.rhc.settings_file`.
- :class:`RHCController`: the model (:class:`RHCModel`), the state (:class:`RHCState`) and the log
  (:class:`RHCLog`); one decision (:func:`lcw.rhc.decision.decide`) maps the model, a state and a
  measurement to the next state.
- the decision problem (:class:`DecisionProblem`), its terms (:mod:`lcw.rhc.terms`,
  :mod:`lcw.rhc.constraints`), the Gauss-Newton/ProxSuite solver (:mod:`lcw.rhc.solver`,
  :mod:`lcw.rhc.qp`) and its first guesses (:mod:`lcw.rhc.guesses`);
- the estimators (:mod:`lcw.rhc.estimation`), the supervisors (:mod:`lcw.rhc.supervisors`), the orbit
  aimed at (:mod:`lcw.rhc.target`);
- walking speed on command (:mod:`lcw.rhc.command`).
"""

from lcw.rhc.command import SpeedCommandedRHC, SpeedRamp, SpeedSchedule
from lcw.rhc.constraints import ContactRows, GuardRows, LiftOffRows, TorqueRows
from lcw.rhc.controller import RHCController
from lcw.rhc.estimation import (
    DisturbanceObserver,
    ImpactEstimator,
    MeasuredState,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    TorsoMassEstimator,
)
from lcw.rhc.guesses import FullStateGuess, TorsoGuess
from lcw.rhc.model import RHCModel
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.qp import LeastSquaresQP, QPResult, SoftRows
from lcw.rhc.records import Belief, DecisionRecord, Plan
from lcw.rhc.settings import Bumps, FreeStepEnd, OneStepHorizon, RHCSettings, TwoStepHorizon
from lcw.rhc.solver import GaussNewtonSettings
from lcw.rhc.state import RHCLog, RHCState
from lcw.rhc.supervisors import EventTrigger, OnPlan, OverdueStep, PathRescue, PlanCheck, StepExtension
from lcw.rhc.target import BeliefOrbit
from lcw.rhc.terms import LookAhead, TorqueChange

__all__ = [
    "Belief",
    "BeliefOrbit",
    "Bumps",
    "ContactRows",
    "DecisionProblem",
    "DecisionRecord",
    "DisturbanceObserver",
    "EventTrigger",
    "FreeStepEnd",
    "FullStateGuess",
    "GaussNewtonSettings",
    "GuardRows",
    "LeastSquaresQP",
    "LiftOffRows",
    "LookAhead",
    "MeasuredState",
    "ImpactEstimator",
    "ModelEstimator",
    "OnPlan",
    "OneStepHorizon",
    "OverdueStep",
    "PathRescue",
    "Plan",
    "PlanCheck",
    "PredictedState",
    "QPResult",
    "RHCController",
    "RHCLog",
    "RHCModel",
    "RHCSettings",
    "RHCState",
    "ReferenceLegs",
    "SoftRows",
    "SpeedCommandedRHC",
    "SpeedRamp",
    "SpeedSchedule",
    "StepExtension",
    "TorqueChange",
    "TorqueRows",
    "TorsoGuess",
    "TorsoMassEstimator",
    "TwoStepHorizon",
]
