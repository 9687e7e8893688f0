"""lcw.rhc.settings: the RHC is composed of parts; a combination that would do nothing cannot be written, the
limits are defined once, and every named profile builds and keeps its designed orbit."""

from __future__ import annotations

import dataclasses

import pytest

from lcw.errors import ControllerError
from lcw.model import LIMITS, PhysicalLimits
from lcw.planning.tracking import TrackingLimits, TrackingSettings
from lcw.rhc import RHCController, RHCSettings, settings

CORE = {"decisions", "weights", "limits", "solver", "prediction", "tracking"}
SLOTS = {"horizon", "bumps", "step_end", "state", "target", "first_guess"}
LISTS = {"objective", "constraints", "estimators", "supervisors"}


def test_the_settings_are_the_core_the_slots_and_the_lists_of_parts():
    assert {f.name for f in dataclasses.fields(RHCSettings)} == CORE | SLOTS | LISTS
    assert set(settings.LISTS) == LISTS and set(settings.SLOTS) | {
        "limits",
        "solver",
        "prediction",
        "tracking",
    } == (SLOTS | {"limits", "solver", "prediction", "tracking"})
    for name, (interface, parts) in settings.LISTS.items():
        for part in parts:
            assert isinstance(part(), interface), (name, part)  # every part of lcw has its list's interface
    paper, recommended = RHCSettings.paper(), RHCSettings.recommended()
    assert paper == RHCSettings() and paper.supervisors == () and paper.estimators == ()
    assert [type(p).__name__ for p in recommended.supervisors] == [
        "OnPlan",
        "StepExtension",
        "PathRescue",
        "PlanCheck",
        "OverdueStep",
    ]
    # the options that act only with another part are fields of that part, not switches here
    for name in (
        "slope_forces",
        "best_first_start",
        "disturbance_median",
        "adapt_tracking",
        "next_step_weight",
        "full_state_first_guess",
        "plan_from_reference",
        "state_estimate",
        "u_max",
        "mu",
    ):
        with pytest.raises(TypeError):
            RHCSettings(**{name: True})


def test_the_limits_are_defined_once():
    s = RHCSettings()
    assert s.limits is LIMITS and (LIMITS.u_max, LIMITS.mu) == (150.0, 0.8)
    c = RHCController.__init__.__defaults__  # no limits of its own
    assert c is None or all(not isinstance(v, PhysicalLimits) for v in c)
    with pytest.raises(ControllerError, match="TrackingLimits.friction_margin 0.5 must be below mu = 0.4"):
        RHCSettings(
            limits=PhysicalLimits(mu=0.4),
            constraints=(),
            tracking=TrackingSettings(limits=TrackingLimits(friction_margin=0.5)),
        )
