"""The receding-horizon controller of section 5 (eqs. 11-20), built from composable parts
(:mod:`lcw.rhc.settings`): the decision problem and its terms, the Gauss-Newton/ProxSuite solver, the first
guesses, the estimators, the event trigger and the rescue, wired together by :class:`RHCController`; and walking speed
on command (:mod:`lcw.rhc.command`)."""

from lcw.rhc.command import SpeedCommandedRHC, SpeedRamp, SpeedSchedule
from lcw.rhc.controller import RHCController
from lcw.rhc.estimation import (
    DisturbanceObserver,
    MeasuredState,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    TorsoMassEstimator,
)
from lcw.rhc.guesses import FullStateGuess, TorsoGuess
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.qp import LeastSquaresQP, QPResult, SoftRows
from lcw.rhc.records import Belief, DecisionRecord, Plan
from lcw.rhc.rescue import PathRescue
from lcw.rhc.retarget import BeliefOrbit
from lcw.rhc.settings import Bumps, FreeStepEnd, OneStepHorizon, RHCSettings, TwoStepHorizon
from lcw.rhc.solver import GaussNewtonSettings, OnPlan
from lcw.rhc.terms import LookAhead, PlanConstraints, TorqueChange
from lcw.rhc.trigger import EventTrigger, StepExtension

__all__ = [
    "Belief",
    "BeliefOrbit",
    "Bumps",
    "DecisionProblem",
    "DecisionRecord",
    "DisturbanceObserver",
    "EventTrigger",
    "FreeStepEnd",
    "FullStateGuess",
    "GaussNewtonSettings",
    "LeastSquaresQP",
    "LookAhead",
    "MeasuredState",
    "ModelEstimator",
    "OnPlan",
    "OneStepHorizon",
    "PathRescue",
    "Plan",
    "PlanConstraints",
    "PredictedState",
    "QPResult",
    "RHCController",
    "RHCSettings",
    "ReferenceLegs",
    "SoftRows",
    "SpeedCommandedRHC",
    "SpeedRamp",
    "SpeedSchedule",
    "StepExtension",
    "TorqueChange",
    "TorsoGuess",
    "TorsoMassEstimator",
    "TwoStepHorizon",
]
