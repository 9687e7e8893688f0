"""Settings of the receding-horizon controller: the core fields, and the parts it is composed of.

:class:`RHCSettings` holds what every RHC has (N_c, the target weights Q, the limits, the solver, the
prediction, the tracking), one frozen settings object per slot, and four lists of parts:

- the horizon (:class:`OneStepHorizon`, eq. 20 as written, or :class:`TwoStepHorizon`), the decision
  vector (:class:`Bumps` on the legs, and optionally a :class:`FreeStepEnd`), the first guess
  (:class:`lcw.rhc.TorsoGuess`, :class:`lcw.rhc.FullStateGuess`), the state estimate
  (:class:`lcw.rhc.MeasuredState`, :class:`lcw.rhc.ReferenceLegs`, :class:`lcw.rhc.PredictedState`) and the
  orbit aimed at (None for the designed one, or :class:`lcw.rhc.BeliefOrbit`);
- ``objective``: the objective terms besides the target (:class:`lcw.rhc.TorqueChange`,
  :class:`lcw.rhc.LookAhead`; :class:`lcw.rhc.terms.Objective`);
- ``constraints``: the constraint terms (:class:`lcw.rhc.TorqueRows`, :class:`lcw.rhc.ContactRows`,
  :class:`lcw.rhc.GuardRows`, :class:`lcw.rhc.LiftOffRows`; :class:`lcw.rhc.constraints.ConstraintTerm`);
- ``estimators``: the model estimates, run in this order at each decision
  (:class:`lcw.rhc.DisturbanceObserver`, :class:`lcw.rhc.TorsoMassEstimator`, :class:`lcw.rhc.ModelEstimator`,
  :class:`lcw.rhc.ImpactEstimator`; :class:`lcw.rhc.estimation.ModelEstimate`);
- ``supervisors``: the parts that act around a decision, asked in this order (:class:`lcw.rhc.OnPlan`,
  :class:`lcw.rhc.EventTrigger`, :class:`lcw.rhc.PlanCheck`, :class:`lcw.rhc.StepExtension`,
  :class:`lcw.rhc.PathRescue`; :class:`lcw.rhc.supervisors.Supervisor`).

Adding a term, an estimator or a supervisor is adding it to its list; a class of one's own that implements
the list's interface is welcome there. A part that only makes sense with another is a field of it (the shifted
start and slope forces of the disturbance observer, the adapted tracking of the torso-mass estimate).
:meth:`RHCSettings.paper` is the paper's RHC (the defaults), :meth:`RHCSettings.recommended` the one lcw
recommends; :mod:`lcw.rhc.settings_file` writes any settings to TOML and reads them back.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, cast

from lcw.config.codec import known
from lcw.errors import ControllerError
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.planning.prediction import PredictorSettings
from lcw.planning.reference import ReferenceFamily
from lcw.planning.tracking import TrackingLimits, TrackingSettings
from lcw.rhc.constraints import (
    PLAN_CONSTRAINTS,
    ConstraintTerm,
    ContactRows,
    GuardRows,
    LiftOffRows,
    TorqueRows,
)
from lcw.rhc.estimation import (
    DisturbanceObserver,
    ImpactEstimator,
    MeasuredState,
    ModelEstimate,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    StateEstimator,
    TorsoMassEstimator,
)
from lcw.rhc.guesses import FullStateGuess, TorsoGuess
from lcw.rhc.qp import SoftRows
from lcw.rhc.solver import GaussNewtonSettings
from lcw.rhc.supervisors import (
    EventTrigger,
    OnPlan,
    OverdueStep,
    PathRescue,
    PlanCheck,
    StepExtension,
    Supervisor,
)
from lcw.rhc.target import BeliefOrbit
from lcw.rhc.terms import LookAhead, Objective, TorqueChange


@dataclass(frozen=True)
class OneStepHorizon:
    """Predict to the next impact (eq. 20 as written)."""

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
        if not (isinstance(w, (int, float)) and w >= 0 and math.isfinite(w)):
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
        j = self.joints
        if not (isinstance(j, tuple) and len(set(j)) == len(j) and all(x in (0, 1) for x in j)):
            raise ControllerError(
                f"Bumps.joints must be distinct legs among 0 (stance) and 1 (swing), got {j!r}"
            )
        for name in ("trust", "bound"):
            v = getattr(self, name)
            if len(v) != 2 or not all(x > 0 and math.isfinite(x) for x in v):
                raise ControllerError(f"Bumps.{name} must be two numbers > 0 (stance, swing; rad), got {v!r}")


@dataclass(frozen=True)
class FreeStepEnd:
    """The step end S2^f as decision variables (eq. 12 calls it a design parameter): the step angle and the
    final leg rates (d_alpha, d_dq1f, d_dq2f) join p (:class:`lcw.planning.ReferenceFamily`). Foot
    placement: a strong and cheap lever on the torso.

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


SLOTS: dict[str, tuple[type, ...]] = {
    "horizon": (OneStepHorizon, TwoStepHorizon),
    "bumps": (Bumps,),
    "step_end": (FreeStepEnd, type(None)),
    "limits": (PhysicalLimits,),
    "solver": (GaussNewtonSettings,),
    "prediction": (PredictorSettings,),
    "tracking": (TrackingSettings,),
    "state": (MeasuredState, ReferenceLegs, PredictedState),
    "target": (BeliefOrbit, type(None)),
    "first_guess": (TorsoGuess, FullStateGuess),
}
"""The slots of :class:`RHCSettings` holding one part, and lcw's types for each (a state estimate of one's
own, a :class:`lcw.rhc.estimation.StateEstimator`, is welcome in ``state`` too)."""

LISTS: dict[str, tuple[type, tuple[type, ...]]] = {
    "objective": (Objective, (TorqueChange, LookAhead)),
    "constraints": (ConstraintTerm, (TorqueRows, ContactRows, GuardRows, LiftOffRows)),
    "estimators": (ModelEstimate, (DisturbanceObserver, TorsoMassEstimator, ModelEstimator, ImpactEstimator)),
    "supervisors": (Supervisor, (OnPlan, EventTrigger, PlanCheck, StepExtension, PathRescue, OverdueStep)),
}
"""The lists of parts of :class:`RHCSettings`: their interface and lcw's own parts of it."""


@dataclass(frozen=True)
class RHCSettings:
    """Settings of the receding-horizon controller (module doc). The defaults are the paper's RHC:
    a one-step horizon, p = two bumps on each leg, N_c = 10, up to 8 Gauss-Newton steps at the first
    decision of a step and 4 later, Q = I, torque-change weight 1e-4, the torque, contact and guard rows.

    Attributes:
        decisions: N_c, decision instants per step (tau_c = t_f / N_c), an integer >= 1.
        weights: diagonal of Q in eq. (20) for the (q3, dq3) errors (1/rad^2, s^2/rad^2), >= 0, not both 0.
        horizon: :class:`OneStepHorizon` or :class:`TwoStepHorizon`.
        bumps: the bump entries of p; step_end: the free step end, or None (S2^f fixed).
        objective: the objective terms besides the target, in order (:mod:`lcw.rhc.terms`).
        constraints: the constraint terms, in the order of their rows (:mod:`lcw.rhc.constraints`; ():
            none, every plan that stands is physical).
        limits: the torque bound and the friction coefficient the plans must respect.
        solver: Gauss-Newton and the QP; prediction: the resolution and backend of the prediction.
        tracking: the leg tracking between decisions.
        state: the state a decision plans from.
        estimators: the model estimates, run in order at each decision (:mod:`lcw.rhc.estimation`).
        target: the orbit aimed at: None for the designed orbit, or :class:`lcw.rhc.BeliefOrbit` (the gait's
            periodic orbit on the believed model).
        supervisors: the parts acting around a decision, asked in order (:mod:`lcw.rhc.supervisors`).
        first_guess: the first guess of a step's first decision when the warm start falls.
    """

    decisions: int = 10
    weights: tuple[float, float] = (1.0, 1.0)
    horizon: OneStepHorizon | TwoStepHorizon = field(default_factory=OneStepHorizon)
    bumps: Bumps = field(default_factory=Bumps)
    step_end: FreeStepEnd | None = None
    objective: tuple[Objective, ...] = (TorqueChange(),)
    constraints: tuple[ConstraintTerm, ...] = PLAN_CONSTRAINTS
    limits: PhysicalLimits = LIMITS
    solver: GaussNewtonSettings = field(default_factory=GaussNewtonSettings)
    prediction: PredictorSettings = field(default_factory=PredictorSettings)
    tracking: TrackingSettings = field(default_factory=TrackingSettings)
    state: StateEstimator = field(default_factory=MeasuredState)
    estimators: tuple[ModelEstimate, ...] = ()
    target: BeliefOrbit | None = None
    supervisors: tuple[Supervisor, ...] = ()
    first_guess: TorsoGuess | FullStateGuess = field(default_factory=TorsoGuess)

    def __post_init__(self) -> None:
        d = self.decisions
        if not isinstance(d, int) or isinstance(d, bool) or d < 1:
            raise ControllerError(f"the number of decisions per step N_c must be an integer >= 1, got {d!r}")
        w = self.weights
        if len(w) != 2 or any(not (x >= 0 and math.isfinite(x)) for x in w) or sum(w) == 0:
            raise ControllerError(f"weights must be two non-negative numbers, not both 0, got {w}")
        for name, types in SLOTS.items():
            value = getattr(self, name)
            own = name == "state" and isinstance(value, StateEstimator)
            if not (isinstance(value, types) or own):
                names = " or ".join("None" if t is type(None) else t.__name__ for t in types)
                raise ControllerError(f"RHCSettings.{name} must be a {names}, got {value!r}")
        for name, (interface, _) in LISTS.items():
            _check_list(name, getattr(self, name), interface)
        self._check_combinations()

    def _check_combinations(self) -> None:
        """The rules between parts."""
        moved = [q for e in self.estimators for q in sorted(e.estimates)]
        twice = sorted({q for q in moved if moved.count(q) > 1})
        if twice:
            raise ControllerError(
                f"RHCSettings.estimators: two estimators move the belief's {', '.join(twice)}"
            )
        if self.target is not None and not {"slope", "torso_mass"} & set(moved):
            raise ControllerError(
                "RHCSettings.target: BeliefOrbit follows the believed model; it needs an estimator of the "
                "slope or the torso mass (e.g. ModelEstimator) in RHCSettings.estimators"
            )
        if (
            isinstance(self.horizon, OneStepHorizon)
            and self.step_end is not None
            and self.step_end.weight == 0
        ):
            raise ControllerError("a free step end with a one-step horizon needs FreeStepEnd.weight > 0")
        if isinstance(self.horizon, TwoStepHorizon) and any(isinstance(t, LookAhead) for t in self.objective):
            raise ControllerError(
                "RHCSettings.objective: LookAhead is for a one-step horizon (TwoStepHorizon "
                "predicts the next impact itself)"
            )
        for term in self.constraints:
            term.check(self.limits)
        t = self.tracking.limits
        if t is not None and not t.friction_margin < self.limits.mu:
            raise ControllerError(
                f"TrackingLimits.friction_margin {t.friction_margin} must be below mu = {self.limits.mu}"
            )

    @classmethod
    def paper(cls) -> RHCSettings:
        """The paper's RHC (section 5): the defaults."""
        return cls()

    @classmethod
    def recommended(cls) -> RHCSettings:
        """The RHC lcw recommends (the ``default`` controller): the paper's, with the step end free under a
        look-ahead and the full-state first guess; contact- and torque-aware tracking; the joint estimate of
        the slope and the torso mass, aimed at the believed plant's orbit, and the estimate of what an impact
        that lasts does to the torso (nothing on lcw's engine, whose impacts are instantaneous); planning from
        the predicted state with its learned bias; a torque-change weight of 0.3 (the paper's on the first
        decision of a speed change); violated rows softened by an exact penalty and a 0.01 rad swing-foot
        clearance; at the last three decisions of a step, the trailing foot planned to lift off at 0.05 m/s or
        more; and the supervisors: the on-plan stop, a longer or shorter step when no plan lands, the
        orbit's virtual constraints for a step no plan saves, checked every 5 ms once the legs are 0.02 rad or
        0.2 rad/s off their reference, and the posture held through a step that outlasts its plan by 8 ms."""
        return cls(
            step_end=FreeStepEnd(weight=0.3),
            objective=(
                TorqueChange(weight=0.3, midstep_weight=0.3, transition_weight=1e-4),
                LookAhead(weight=1.0, transition_weight=0.0),
            ),
            constraints=(
                TorqueRows(),
                ContactRows(),
                GuardRows(clearance=0.01),
                LiftOffRows(margin=0.05, window=0.25),
            ),
            solver=GaussNewtonSettings(soft_rows=SoftRows(linear=1e3)),
            tracking=TrackingSettings(limits=TrackingLimits()),
            state=PredictedState(gain=(0.0, 0.3), bias_rate=0.5),
            estimators=(ModelEstimator(rate=(0.0025, 0.125)), ImpactEstimator()),
            target=BeliefOrbit(),
            supervisors=(
                OnPlan(),
                StepExtension(),
                PathRescue(),
                PlanCheck(interval=0.005, threshold=(0.02, 0.2)),
                OverdueStep(),
            ),
            first_guess=FullStateGuess(),
        )

    def family(self) -> ReferenceFamily:
        """The reference family of the present step: the bumps, and the end parameters if the step end is
        free."""
        return ReferenceFamily(bump_joints=self.bumps.joints, end_parameters=self.step_end is not None)

    def check_intervals(self) -> tuple[float, ...]:
        """The check instants' intervals the supervisors want between decision instants (s)."""
        return tuple(x for part in self.supervisors if (x := part.check_interval()) is not None)

    def overdue_delays(self) -> tuple[float, ...]:
        """The delays past the planned impact at which the supervisors want to be asked (s)."""
        return tuple(x for part in self.supervisors if (x := part.overdue_delay()) is not None)

    def part(self, name: str) -> Any:
        """The part named ``name`` in one of the lists (its ``name``, e.g. "rescue", or its class name), None
        if there is none."""
        for list_name in LISTS:
            for part in getattr(self, list_name):
                if name in (part.name, type(part).__name__):
                    return part
        return None


class _Part(Protocol):
    """What the parts of every list have: each list's interface declares its ``name``."""

    name: ClassVar[str]


def _check_list(name: str, parts: object, interface: type) -> None:
    """``parts`` is a tuple of frozen parts with the list's interface, at most one of each class and name."""
    if not isinstance(parts, tuple):
        raise ControllerError(f"RHCSettings.{name} must be a tuple of parts, got {parts!r}")
    seen: set[str] = set()
    for k, part in enumerate(parts):
        if not isinstance(part, interface):
            raise ControllerError(
                f"RHCSettings.{name}[{k}] must be a {interface.__name__} (e.g. one of lcw's), got {part!r}"
            )
        for key in (type(part).__name__, cast(_Part, part).name):
            if key in seen:
                raise ControllerError(f"RHCSettings.{name}: {key} appears twice")
            seen.add(key)


known(
    RHCSettings,
    *(cls for types in SLOTS.values() for cls in types),
    *(c for _, cs in LISTS.values() for c in cs),
)
