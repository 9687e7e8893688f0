"""Settings of the receding-horizon controller: the core fields, and one small settings object per part.

:class:`RHCSettings` holds what every RHC has (N_c, the target weights Q, the limits, the solver, the
prediction, the tracking) and the parts it is composed of, each its own frozen settings object with its
units and ranges:

- the horizon: :class:`OneStepHorizon` (eq. 20 as written, optionally with a :class:`lcw.rhc.LookAhead`) or
  :class:`TwoStepHorizon`;
- the decision vector: :class:`Bumps` on the legs, and optionally a :class:`FreeStepEnd`;
- the terms: :class:`lcw.rhc.TorqueChange`, :class:`lcw.rhc.PlanConstraints`;
- the estimators: the state (:class:`lcw.rhc.MeasuredState`, :class:`lcw.rhc.ReferenceLegs`,
  :class:`lcw.rhc.PredictedState`), the disturbance (:class:`lcw.rhc.DisturbanceObserver`), the torso mass
  (:class:`lcw.rhc.TorsoMassEstimator`);
- the event trigger (:class:`lcw.rhc.EventTrigger`), the step extension (:class:`lcw.rhc.StepExtension`), the
  rescue of a step no plan saves (:class:`lcw.rhc.PathRescue`) and the first guess
  (:class:`lcw.rhc.TorsoGuess`, :class:`lcw.rhc.FullStateGuess`).

A part that only makes sense with another is a field of it (the look-ahead of the one-step horizon, the
disturbance-shifted start and the slope forces of the observer, the adapted tracking of the torso-mass
estimate), so a combination that would do nothing cannot be written. The defaults are the paper's RHC.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lcw.errors import ControllerError
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.planning.prediction import PredictorSettings
from lcw.planning.reference import ReferenceFamily
from lcw.planning.tracking import TrackingSettings
from lcw.rhc.estimation import (
    DisturbanceObserver,
    MeasuredState,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    TorsoMassEstimator,
)
from lcw.rhc.guesses import FullStateGuess, TorsoGuess
from lcw.rhc.rescue import PathRescue
from lcw.rhc.retarget import BeliefOrbit
from lcw.rhc.solver import GaussNewtonSettings
from lcw.rhc.terms import LookAhead, PlanConstraints, TorqueChange
from lcw.rhc.trigger import EventTrigger, StepExtension


@dataclass(frozen=True)
class OneStepHorizon:
    """Predict to the next impact (eq. 20 as written).

    Attributes:
        look_ahead: the look-ahead term on the post-impact state (None: none; see :class:`lcw.rhc.LookAhead`).
    """

    look_ahead: LookAhead | None = None
    steps = 1


@dataclass(frozen=True)
class TwoStepHorizon:
    """Predict two impacts ahead (:mod:`lcw.planning.horizon`): the next step starts at the predicted
    post-impact state, follows the next family (bumps only, ending at the nominal S2^f), and the decision
    targets the torso after that impact too.

    Attributes:
        intermediate_weight: relative weight of the torso error after the first impact (the last has weight
            1), >= 0.
    """

    intermediate_weight: float = 0.01
    steps = 2

    def __post_init__(self) -> None:
        w = self.intermediate_weight
        if not (w >= 0 and math.isfinite(w)):
            raise ControllerError(f"TwoStepHorizon.intermediate_weight out of range: {w!r}")


@dataclass(frozen=True)
class Bumps:
    """The bump entries of p (:class:`lcw.planning.ReferenceFamily`): two bumps on each of ``joints``.

    Attributes:
        joints: the legs that get bumps (0 = stance q1, 1 = swing q2).
        trust: largest change of a (stance, swing) bump in one Gauss-Newton step (rad), > 0. The swing leg is
            light: its bumps are a cheap lever and may move further.
        bound: |bump| <= bound for (stance, swing) bumps (rad), > 0.
    """

    joints: tuple[int, ...] = (0, 1)
    trust: tuple[float, float] = (0.1, 0.3)
    bound: tuple[float, float] = (0.4, 1.0)

    def __post_init__(self) -> None:
        for name in ("trust", "bound"):
            v = getattr(self, name)
            if len(v) != 2 or not all(x > 0 and math.isfinite(x) for x in v):
                raise ControllerError(f"Bumps.{name} must be two numbers > 0 (stance, swing; rad), got {v!r}")


@dataclass(frozen=True)
class FreeStepEnd:
    """The step end S2^f as decision variables (eq. 12 calls it a design parameter): the step angle and the
    final leg rates (d_alpha, d_dq1f, d_dq2f) join p (:class:`lcw.planning.ReferenceFamily`). Foot
    placement: a strong and cheap lever on the torso (docs/push.md).

    Attributes:
        weight: R on the end entries (per rad^2 and (rad/s)^2), >= 0; > 0 with a one-step horizon.
        trust: their largest change in one Gauss-Newton step (rad, rad/s), > 0.
        bound: |entry| <= bound (rad, rad/s), > 0.
    """

    weight: float = 1e-3
    trust: float = 0.3
    bound: float = 1.0

    def __post_init__(self) -> None:
        checks = {
            "weight": self.weight >= 0 and math.isfinite(self.weight),
            "trust": self.trust > 0 and math.isfinite(self.trust),
            "bound": self.bound > 0 and math.isfinite(self.bound),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(f"FreeStepEnd.{name} out of range: {getattr(self, name)!r}")


_PARTS: dict[str, tuple[type, ...]] = {
    "horizon": (OneStepHorizon, TwoStepHorizon),
    "bumps": (Bumps,),
    "step_end": (FreeStepEnd, type(None)),
    "torque_change": (TorqueChange,),
    "constraints": (PlanConstraints, type(None)),
    "limits": (PhysicalLimits,),
    "solver": (GaussNewtonSettings,),
    "prediction": (PredictorSettings,),
    "tracking": (TrackingSettings,),
    "state": (MeasuredState, ReferenceLegs, PredictedState),
    "disturbance": (DisturbanceObserver, type(None)),
    "torso_mass": (TorsoMassEstimator, type(None)),
    "model": (ModelEstimator, type(None)),
    "retarget": (BeliefOrbit, type(None)),
    "trigger": (EventTrigger, type(None)),
    "extension": (StepExtension, type(None)),
    "rescue": (PathRescue, type(None)),
    "first_guess": (TorsoGuess, FullStateGuess),
}
"""The parts of :class:`RHCSettings` and the types each may take."""


@dataclass(frozen=True)
class RHCSettings:
    """Settings of the receding-horizon controller (module doc). The defaults are the paper's RHC:
    a one-step horizon, p = two bumps on each leg, N_c = 10, up to 8 Gauss-Newton steps at the first
    decision of a step and 4 later, Q = I, torque-change weight 1e-4 (docs/controller.md).

    Attributes:
        decisions: N_c, decision instants per step (tau_c = t_f / N_c), an integer >= 1.
        weights: diagonal of Q in eq. (20) for the (q3, dq3) errors (1/rad^2, s^2/rad^2), >= 0, not both 0.
        horizon: :class:`OneStepHorizon` or :class:`TwoStepHorizon`.
        bumps: the bump entries of p; step_end: the free step end, or None (S2^f fixed).
        torque_change: the torque-change term; constraints: the linearized torque and contact constraints and
            the physical check of plans (None: neither).
        limits: the torque bound and the friction coefficient the plans must respect.
        solver: Gauss-Newton and the QP; prediction: the resolution and backend of the prediction.
        tracking: the leg tracking between decisions.
        state: the state a decision plans from; disturbance: the disturbance observer or None;
            torso_mass: the torso-mass estimate or None; model: the joint estimate of the slope and the
            torso mass (:class:`lcw.rhc.ModelEstimator`; its predictions and tracking run on the belief) or
            None.
        retarget: aim at the gait's periodic orbit on the believed model (:class:`lcw.rhc.BeliefOrbit`),
            or None (the designed orbit's S1^f).
        trigger: event-triggered extra decisions, or None.
        extension: a longer or shorter step when a mid-step decision finds no plan landing on the orbit
            (:class:`lcw.rhc.StepExtension`), or None (every step lasts the orbit's t_f, or the speed
            command's duration).
        rescue: the orbit's virtual constraints for the rest of a step whose mid-step decision finds no plan
            (:class:`lcw.rhc.PathRescue`), or None (the plan in force is kept).
        first_guess: the first guess of a step's first decision when the warm start falls.
    """

    decisions: int = 10
    weights: tuple[float, float] = (1.0, 1.0)
    horizon: OneStepHorizon | TwoStepHorizon = field(default_factory=OneStepHorizon)
    bumps: Bumps = field(default_factory=Bumps)
    step_end: FreeStepEnd | None = None
    torque_change: TorqueChange = field(default_factory=TorqueChange)
    constraints: PlanConstraints | None = field(default_factory=PlanConstraints)
    limits: PhysicalLimits = LIMITS
    solver: GaussNewtonSettings = field(default_factory=GaussNewtonSettings)
    prediction: PredictorSettings = field(default_factory=PredictorSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    state: MeasuredState | ReferenceLegs | PredictedState = field(default_factory=MeasuredState)
    disturbance: DisturbanceObserver | None = None
    torso_mass: TorsoMassEstimator | None = None
    model: ModelEstimator | None = None
    retarget: BeliefOrbit | None = None
    trigger: EventTrigger | None = None
    extension: StepExtension | None = None
    rescue: PathRescue | None = None
    first_guess: TorsoGuess | FullStateGuess = field(default_factory=TorsoGuess)

    def __post_init__(self) -> None:
        if not isinstance(self.decisions, int) or isinstance(self.decisions, bool) or self.decisions < 1:
            raise ControllerError(
                f"the number of decisions per step N_c must be an integer >= 1, got {self.decisions!r}"
            )
        w = self.weights
        if len(w) != 2 or any(not (x >= 0 and math.isfinite(x)) for x in w) or sum(w) == 0:
            raise ControllerError(f"weights must be two non-negative numbers, not both 0, got {w}")
        for name, types in _PARTS.items():
            value = getattr(self, name)
            if not isinstance(value, types):
                names = " or ".join("None" if t is type(None) else t.__name__ for t in types)
                raise ControllerError(f"RHCSettings.{name} must be a {names}, got {value!r}")
        if self.model is not None and self.torso_mass is not None:
            raise ControllerError("RHCSettings.model estimates the torso mass itself: leave torso_mass None")
        if self.retarget is not None and self.model is None:
            raise ControllerError(
                "RHCSettings.retarget follows the believed model: it needs a model estimate"
            )
        if (
            isinstance(self.horizon, OneStepHorizon)
            and self.step_end is not None
            and self.step_end.weight == 0
        ):
            raise ControllerError("a free step end with a one-step horizon needs FreeStepEnd.weight > 0")
        c, lim = self.constraints, self.limits
        if c is not None and not c.torque_margin < lim.u_max:
            raise ControllerError(
                f"PlanConstraints.torque_margin {c.torque_margin} N m must be below u_max = {lim.u_max} N m"
            )
        if c is not None and not c.friction_margin < lim.mu:
            raise ControllerError(
                f"PlanConstraints.friction_margin {c.friction_margin} must be below mu = {lim.mu}"
            )
        check = None if self.rescue is None else self.rescue.check
        if check is not None and self.trigger is not None and check.interval != self.trigger.interval:
            raise ControllerError(
                f"PathRescue.check checks at the event trigger's instants: its interval {check.interval} s "
                f"must be the trigger's {self.trigger.interval} s"
            )
        t = self.tracking.limits
        if t is not None and not t.friction_margin < lim.mu:
            raise ControllerError(
                f"TrackingLimits.friction_margin {t.friction_margin} must be below mu = {lim.mu}"
            )

    def checks(self) -> EventTrigger | None:
        """The trigger whose ``interval`` sets the check instants between decisions: the event trigger's, else
        the rescue's check's, else None (no checks)."""
        if self.trigger is not None:
            return self.trigger
        return None if self.rescue is None else self.rescue.check

    def family(self) -> ReferenceFamily:
        """The reference family of the present step: the bumps, and the end parameters if the step end is
        free."""
        return ReferenceFamily(bump_joints=self.bumps.joints, end_parameters=self.step_end is not None)
