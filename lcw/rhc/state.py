"""What changes while the RHC walks: its state (:class:`RHCState`), and its log (:class:`RHCLog`).

The controller is its model (:class:`lcw.rhc.RHCModel`: what the gait and the settings fix), a state and a
log. A decision (:func:`lcw.rhc.decision.decide`) maps the model, a state and a measurement to a new state
and a record; the controller keeps the new state and logs the record. The state is a frozen value, so a
supervisor previews a decision by deciding from a state and keeping or dropping the result.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import numpy as np

from lcw.planning.tracking import TrackingLaw
from lcw.planning.virtual import PathLaw
from lcw.rhc.records import Belief, DecisionRecord, Plan
from lcw.rhc.target import AimedOrbit


@dataclass(frozen=True)
class RHCState:
    """The RHC's state between two calls of the simulator.

    Attributes:
        belief: what the controller believes of the model (:class:`lcw.rhc.Belief`).
        orbit: the orbit aimed at (:class:`lcw.rhc.target.AimedOrbit`).
        step: the present step's index (-1 before the first); t_k: its start (s); i: its last decision
            instant's index.
        plan: the plan in force (None before the first decision, and in a rescued step).
        law: the leg tracking of the plan in force (the last one, in a rescued step).
        rescue: the law holding the rest of the present step (:class:`lcw.rhc.PathRescue`), or None.
        transition: the present step aims at a new orbit; retargeted: the coming one will
            (:meth:`lcw.rhc.RHCController.retarget`).
        step_time: the present step's duration when a supervisor changed it (s;
            :class:`lcw.rhc.StepExtension`), else None (the model's).
        planned_error: the predicted torso error of the present step's last decision kept (None: none yet).
        touchdown: (time s, swing angle q2 rad) of the touchdown an engine whose impacts last reported
            during the present step (:meth:`lcw.rhc.RHCController.touchdown`); None: none.
    """

    belief: Belief
    orbit: AimedOrbit
    step: int = -1
    t_k: float = 0.0
    i: int = 0
    plan: Plan | None = None
    law: TrackingLaw | None = None
    rescue: PathLaw | None = None
    transition: bool = False
    retargeted: bool = False
    step_time: float | None = None
    planned_error: float | None = None
    touchdown: tuple[float, float] | None = None

    def next_step(self, t: float) -> RHCState:
        """The state at the start of the next step, at t (s): its first decision comes next."""
        return dataclasses.replace(
            self,
            step=self.step + 1,
            t_k=t,
            i=0,
            rescue=None,
            transition=self.retargeted,
            retargeted=False,
            step_time=None,
            planned_error=None,
            touchdown=None,
        )

    def rescued(self, law: PathLaw) -> RHCState:
        """The rest of the step held by ``law``: no plan predicts it (the next step starts as a run does)."""
        return dataclasses.replace(self, plan=None, rescue=law)


@dataclass
class RHCLog:
    """The records of a walk.

    Attributes:
        decisions: the :class:`lcw.rhc.DecisionRecord` of every decision kept.
        triggered: times (s) of the decisions made between decision instants (:class:`lcw.rhc.EventTrigger`,
            and the decisions of a :class:`lcw.rhc.PlanCheck` that were kept).
        rescues: times (s) from which the rescue held a step (:class:`lcw.rhc.PathRescue`): a supervisor's
            law taking over at a decision.
        overdue: times (s) from which a step that outlasted its plan was held by its posture
            (:class:`lcw.rhc.OverdueStep`): a supervisor's law taking over without a decision.
        checks: the record of every decision of a :class:`lcw.rhc.PlanCheck`, kept or forgotten (a kept one
            is in ``decisions`` too).
    """

    decisions: list[DecisionRecord] = field(default_factory=list)
    triggered: list[float] = field(default_factory=list)
    rescues: list[float] = field(default_factory=list)
    overdue: list[float] = field(default_factory=list)
    checks: list[DecisionRecord] = field(default_factory=list)

    def step_statistics(self, step: int) -> tuple[int, int]:
        """(QP solves, failed decisions) during step ``step``."""
        ds = [d for d in self.decisions if d.step == step]
        return sum(d.iterations for d in ds), sum(1 for d in ds if d.failed)

    def aimed_at(self, step: int) -> np.ndarray | None:
        """The target S1^f the last decision of step ``step`` aimed at (rad, rad/s): the designed orbit's, or
        the believed plant's with :class:`lcw.rhc.BeliefOrbit`; None if the step had no decision."""
        last = next((d for d in reversed(self.decisions) if d.step == step), None)
        return None if last is None or last.target is None else last.target.copy()

    def decision_times(self) -> list[float]:
        """Wall-clock time of every decision so far (s)."""
        return [d.wall_time for d in self.decisions]
