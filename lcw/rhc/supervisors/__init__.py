"""The supervisors of the RHC, one file each; the interface is :class:`Supervisor`
(:mod:`lcw.rhc.supervisors.base`)."""

from lcw.rhc.supervisors.base import (
    NEVER,
    Outcome,
    Planner,
    Request,
    SupervisedModel,
    Supervisor,
    SupervisorBase,
    Watch,
)
from lcw.rhc.supervisors.extension import StepExtension
from lcw.rhc.supervisors.on_plan import OnPlan
from lcw.rhc.supervisors.overdue import OverdueStep
from lcw.rhc.supervisors.rescue import PathRescue
from lcw.rhc.supervisors.trigger import EventTrigger, PlanCheck

__all__ = [
    "NEVER",
    "EventTrigger",
    "OnPlan",
    "Outcome",
    "OverdueStep",
    "PathRescue",
    "PlanCheck",
    "Planner",
    "Request",
    "StepExtension",
    "SupervisedModel",
    "Supervisor",
    "SupervisorBase",
    "Watch",
]
