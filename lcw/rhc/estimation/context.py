"""What the estimators know of the controller, and the interfaces they implement.

- a state estimate (:class:`StateEstimator`) gives the state a decision plans from, from the measured one
  and what the controller remembers (the plan in force, the belief);
- a model estimate (:class:`ModelEstimate`) updates the belief (:class:`lcw.rhc.Belief`) at each decision
  from the torso state planned from.

Both are frozen settings with no state of their own: what they remember between decisions is in the belief
and in the plan in force (:class:`lcw.rhc.Plan`: where and with what the last decision planned).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from lcw.model.point_mass import TORSO
from lcw.planning.prediction import CompiledPredictor, TorsoPredictor
from lcw.planning.tracking import Tracker, TrackingLaw, TrackingSettings
from lcw.rhc.records import Belief, Plan, Touchdown

Estimate = tuple[np.ndarray, np.ndarray, Belief]
"""(q, dq, belief): the state to plan from (rad, rad/s) and the belief with what the estimate learned."""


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


@runtime_checkable
class StateEstimator(Protocol):
    """The state a decision plans from."""

    def estimate(
        self,
        *,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        impact: bool,
        plan: Plan | None,
        step: int,
        law: TrackingLaw | None,
        belief: Belief,
        context: EstimationContext,
    ) -> Estimate:
        """The state to plan from at t (s) for the measured (q, dq) (rad, rad/s; for ``impact``, the
        post-impact state of the step starting at t), with the plan in force of step ``step``, the tracking
        ``law`` in force and the belief; and the belief after it."""


@runtime_checkable
class ModelEstimate(Protocol):
    """An estimate of the model the predictions use, kept in the belief.

    Attributes:
        name: its name in overrides (``--set NAME.FIELD=VALUE``).
        estimates: the quantities of the belief it moves ("disturbance", "slope", "torso_mass"): two
            estimators of the settings may not move the same one.

    An estimator may also have the boolean attributes ``adapts_tracking`` (the leg tracking's computed torque
    runs on the believed model too), ``shifted_start`` and ``slope_forces`` (the decision reads the
    estimated disturbance as a shifted start and as a slope's forces, :class:`lcw.rhc.DisturbanceObserver`);
    without them, False.
    """

    name: ClassVar[str]
    estimates: ClassVar[frozenset[str]]

    def prepare(self, belief: Belief, context: EstimationContext) -> Belief:
        """The belief before the first observation; raises :class:`lcw.errors.ControllerError` if the
        controller cannot run this estimate (e.g. on the Pinocchio prediction backend)."""

    def update(
        self,
        belief: Belief,
        *,
        plan: Plan | None,
        step: int,
        t: float,
        torso: np.ndarray,
        first: bool,
        context: EstimationContext,
        touchdown: Touchdown | None = None,
    ) -> Belief:
        """The belief after observing the torso state ``torso`` (rad, rad/s) planned from at t of step
        ``step`` (``first``: its first decision), with the plan in force; ``touchdown``: at the first
        decision of a step that started after an impact that lasted, that impact (None otherwise)."""


def capability(estimator: object, name: str) -> bool:
    """The estimator's optional boolean attribute ``name`` (:class:`ModelEstimate`), False without one."""
    return bool(getattr(estimator, name, False))


def believed_predictor(
    context: EstimationContext, slope: float, mass: float, known: TorsoPredictor | None = None
) -> CompiledPredictor:
    """The controller's prediction on its point-mass model on the slope ``slope`` (rad) with the torso mass
    ``mass`` (kg): ``known`` itself if it is that predictor already (compiled, the controller's settings, a
    model with the same numbers; its kernel arguments are then not computed again), else a new one. Needs the
    compiled backend (the point-mass kernels carry the slope as tilted gravity)."""
    base = CompiledPredictor.require(context.predictor, "an estimate of the slope or the torso mass")
    if isinstance(known, CompiledPredictor) and known.settings == base.settings:
        if known.model.varies(base.model, TORSO, mass, slope):
            return known  # (without building the model to compare)
        model = base.model.with_mass(TORSO, mass).with_slope(slope)
        if known.model.same(model):
            return known
        return base.with_model(model)
    return base.with_model(base.model.with_mass(TORSO, mass).with_slope(slope))
