"""Named RHC profiles: the option sets of :mod:`lcw.rhc` measured against disturbances, by name.

Each profile is an :class:`lcw.rhc.RHCSettings` composed of parts (docs/ names the measurements):

- ``rhc``: the paper's RHC (the defaults); ``rhc2``: a 2-step horizon with the step end (step angle, final
  leg rates) free.
- ``rhc-r``, ``rhc2-r``: contact- and torque-aware tracking, event-triggered re-planning, planning from the
  reference's legs (docs/robustness.md).
- ``rhc-o``, ``rhc2-o``: the disturbance observer (docs/observer.md).
- ``rhc-s``, ``rhc2-s``: the observer with the disturbance-shifted first start (docs/slope.md).
- ``rhc-a``, ``rhc2-a``, ``rhc-at``, ``rhc2-at``: the adaptive torso mass, and with the tracking on the
  estimate too (docs/adaptive.md).
- ``rhc-n``: planning from the predicted state, a larger torque-change weight mid-step, softer tracking
  (docs/noise.md).
- ``rhc-p``, ``rhc-pl``: the free step end with the look-ahead and the full-state first guess, and with the
  contact- and torque-aware tracking too (docs/push.md); no look-ahead on the steps of a speed change
  (``LookAhead.transition_weight``, docs/gait_family.md).
- ``rhc-m``: ``rhc-pl`` with the joint estimate of the ground slope and the torso mass
  (:class:`lcw.rhc.ModelEstimator`) and the target moved to the believed plant's periodic orbit
  (:class:`lcw.rhc.BeliefOrbit`), for slopes and torso-mass errors (docs/model_belief.md).
- ``rhc-mn``: ``rhc-m`` for sensor noise too: planning from the plan's predicted state, the legs on the
  reference and the torso moved 0.3 of the way to the measurement after the prediction's learned bias
  (:class:`lcw.rhc.PredictedState` with ``bias_rate``), a torque-change weight of 0.3 at every decision, the
  swing foot planned at least 0.01 rad above the ground before its impact (``PlanConstraints.guard_clearance``,
  above the tracking error noise leaves), the model estimate moving at a quarter of ``rhc-m``'s rate (noise
  moves it less), keeping the plan at mid-step decisions that find the walker on plan
  (:class:`lcw.rhc.OnPlan`), stepping from an unphysical plan with its violated rows softened by an exact
  penalty (``PlanConstraints.violated``), the paper's torque-change weight at the first decision of a step
  of a speed change (``TorqueChange.transition_weight``, docs/gait_family.md), and a longer or a shorter
  step when a mid-step decision finds no plan landing on the orbit (:class:`lcw.rhc.StepExtension`, for
  pushes backwards and forward and for downhill slopes), and the orbit's virtual constraints for the rest of
  a step whose plan in force falls while no plan lands near the orbit and the walker has more energy than on
  the orbit (:class:`lcw.rhc.PathRescue`, checked every 5 ms once the legs are 0.02 rad or 0.2 rad/s off
  their reference, saturated at the plans' torque bound; for large forward pushes, docs/rescue.md): the
  scripts' default controller (docs/model_belief.md).

A profile's settings take ``"path=value"`` changes (:func:`lcw.controllers.overrides.with_overrides`), the
command-line option ``--set`` of the scripts.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, replace

from lcw.controllers.overrides import with_overrides
from lcw.errors import ControllerError
from lcw.planning.tracking import TrackingLimits, TrackingSettings
from lcw.rhc import (
    BeliefOrbit,
    DisturbanceObserver,
    EventTrigger,
    FreeStepEnd,
    FullStateGuess,
    LookAhead,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    RHCSettings,
    TorqueChange,
    TorsoMassEstimator,
    TwoStepHorizon,
)


@dataclass(frozen=True)
class Profile:
    """A named RHC configuration: its label for tables and its settings."""

    label: str
    settings: RHCSettings


_RHC = RHCSettings.paper()
_RHC2 = RHCSettings(horizon=TwoStepHorizon(), step_end=FreeStepEnd())
_ROBUST = {
    "tracking": TrackingSettings(limits=TrackingLimits()),
    "supervisors": (EventTrigger(interval=0.01),),
    "state": ReferenceLegs(),
}
_OBSERVER = {"estimators": (DisturbanceObserver(),)}
_SLOPE = {"estimators": (DisturbanceObserver(shifted_start=True),)}
_PUSH = {
    "step_end": FreeStepEnd(weight=0.3),
    "objective": (TorqueChange(), LookAhead(weight=1.0, transition_weight=0.0)),
    "first_guess": FullStateGuess(),
}
_MODEL_BELIEF = replace(
    _RHC,
    **_PUSH,
    tracking=TrackingSettings(limits=TrackingLimits()),
    estimators=(ModelEstimator(),),
    target=BeliefOrbit(),
)

PROFILES: dict[str, Profile] = {
    "rhc": Profile("RHC", _RHC),
    "rhc2": Profile("RHC, 2-step horizon with free step end", _RHC2),
    "rhc-r": Profile("RHC, robust tracking and re-planning", replace(_RHC, **_ROBUST)),
    "rhc2-r": Profile("RHC 2-step, robust tracking and re-planning", replace(_RHC2, **_ROBUST)),
    "rhc-o": Profile("RHC, disturbance observer", replace(_RHC, **_OBSERVER)),
    "rhc2-o": Profile("RHC 2-step, disturbance observer", replace(_RHC2, **_OBSERVER)),
    "rhc-s": Profile("RHC, slope profile (observer, shifted first start)", replace(_RHC, **_SLOPE)),
    "rhc2-s": Profile("RHC 2-step, slope profile (observer, shifted first start)", replace(_RHC2, **_SLOPE)),
    "rhc-a": Profile("RHC, adaptive torso mass", replace(_RHC, estimators=(TorsoMassEstimator(),))),
    "rhc2-a": Profile("RHC 2-step, adaptive torso mass", replace(_RHC2, estimators=(TorsoMassEstimator(),))),
    "rhc-at": Profile(
        "RHC, adaptive torso mass and tracking",
        replace(_RHC, estimators=(TorsoMassEstimator(adapt_tracking=True),)),
    ),
    "rhc2-at": Profile(
        "RHC 2-step, adaptive torso mass and tracking",
        replace(_RHC2, estimators=(TorsoMassEstimator(adapt_tracking=True),)),
    ),
    "rhc-n": Profile(
        "RHC, noise profile (predicted state, mid-step torque weight, tracking 15 rad/s)",
        replace(
            _RHC,
            state=PredictedState(gain=(0.0, 0.3)),
            objective=(TorqueChange(weight=0.1, midstep_weight=1.0),),
            tracking=TrackingSettings(frequency=15.0),
        ),
    ),
    "rhc-p": Profile("RHC, push profile (free step end, look-ahead)", replace(_RHC, **_PUSH)),
    "rhc-pl": Profile(
        "RHC, push profile with tracking limits",
        replace(_RHC, **_PUSH, tracking=TrackingSettings(limits=TrackingLimits())),
    ),
    "rhc-m": Profile(
        "RHC, model belief (rhc-pl, slope and torso-mass estimate, retargeted orbit)", _MODEL_BELIEF
    ),
    "rhc-mn": Profile(
        "RHC, model belief for noise (rhc-m, predicted state with learned bias, torque-change weight, on-plan stop) "
        "with the orbit's virtual constraints as rescue",
        RHCSettings.recommended(),
    ),
}
"""The named profiles (module doc)."""


def profile(
    name: str, decisions: int | None = None, overrides: Iterable[str] = ()
) -> tuple[RHCSettings, str]:
    """(settings, label) of the profile ``name`` with N_c = ``decisions`` (None: the profile's) and the
    ``overrides`` of :func:`with_overrides`. Raises :class:`lcw.errors.ControllerError` on an unknown name, a
    bad override or settings out of their ranges."""
    entry = PROFILES.get(name)
    if entry is None:
        raise ControllerError(f"unknown RHC profile {name!r}; choose one of {tuple(PROFILES)}")
    settings = entry.settings if decisions is None else replace(entry.settings, decisions=decisions)
    settings = with_overrides(settings, overrides)
    return settings, f"{entry.label} (N_c = {settings.decisions})"
