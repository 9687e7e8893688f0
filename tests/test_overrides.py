"""lcw.config.overrides: a ``"path=value"`` override changes exactly the field it names, a part of a list is
found by its name, a part of one of several kinds is replaced by naming the kind, and a bad override is
refused with an error naming it (of the kind the caller asks for)."""

from __future__ import annotations

import math
import re

import pytest

from lcw.config import with_overrides
from lcw.controllers import load_settings
from lcw.engines import HeldTorques, MujocoSettings, TorsoServo
from lcw.errors import ControllerError, EngineError
from lcw.rhc import RHCSettings, TwoStepHorizon


def test_overrides_change_the_named_field_only():
    s = load_settings("rhc-o").settings
    t = with_overrides(
        s, ["disturbance.rate=inf", "disturbance.median=true", "bumps.trust=0.2,0.4", "decisions=12"]
    )
    (d,), (d0,) = t.estimators, s.estimators
    assert d.rate == math.inf and d.median and t.bumps.trust == (0.2, 0.4)
    assert t.decisions == 12 and d.bound == d0.bound and t.weights == s.weights
    assert with_overrides(load_settings("rhc-r").settings, ["trigger=none"]).supervisors == ()
    paper = with_overrides(RHCSettings.paper(), ["torque_change.midstep_weight=0.5"])
    assert paper.part("torque_change").midstep_weight == 0.5
    recommended = with_overrides(RHCSettings.recommended(), ["extension.shorter="])
    assert recommended.part("extension").shorter == ()  # nothing: ()
    assert with_overrides(recommended, ["StepExtension.shorter=0.2"]).part("extension").shorter == (0.2,)
    kept = [type(p).__name__ for p in with_overrides(recommended, ["rescue=none"]).supervisors]
    assert kept == ["OnPlan", "StepExtension", "PlanCheck", "OverdueStep"]
    kept = [type(p).__name__ for p in with_overrides(recommended, ["overdue=none"]).supervisors]
    assert kept == ["OnPlan", "StepExtension", "PathRescue", "PlanCheck"]
    assert with_overrides(recommended, ["overdue.delay=0.002"]).part("overdue").delay == 0.002


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("decisions", "not PATH=VALUE"),
        ("wings=1", "no field or part 'wings'"),
        ("disturbance.rate=1", "no field or part 'disturbance'.*its parts: torque_change, torque, contact"),
        ("torque_change=1", "can be removed .* or have its fields set"),
        ("horizon=1", "'1' is no kind of this part; its kinds: OneStepHorizon, TwoStepHorizon"),
        ("state=1", "a part cannot be given as text"),
        ("decisions=0", "N_c must be an integer >= 1"),
        ("decisions=none", "cannot be none"),
        ("torque_change.weight=-1", "TorqueChange.weight out of range"),
        ("limits.u_max=5", "margin 10.0 N m must be below u_max = 5.0"),
        ("weights=0,0", "not both 0"),
        ("solver.tolerance=abc", "'abc' is not a valid float"),
        ("bumps.trust=", "Bumps"),
    ],
)
def test_bad_overrides_are_refused(override, message):
    with pytest.raises(ControllerError, match=message):
        with_overrides(RHCSettings(), [override])


def test_a_part_of_several_kinds_is_replaced_by_naming_its_kind():
    """By the dataclasses of the field's annotation, or by the names its metadata gives (a protocol-typed
    field, MujocoSettings.impact_law): the kind's defaults, whose fields later overrides set."""
    assert with_overrides(RHCSettings(), ["horizon=TwoStepHorizon"]).horizon == TwoStepHorizon()
    base = MujocoSettings(impact_law=TorsoServo(saturation="weighted"))
    for name in ("hold", "HeldTorques"):
        assert with_overrides(base, [f"impact_law={name}"]) == MujocoSettings(impact_law=HeldTorques())
    assert with_overrides(base, ["impact_law=servo"]).impact_law == TorsoServo()
    scaled = with_overrides(MujocoSettings(), ["impact_law.saturation=scale", "retraction.clearance=0.03"])
    assert scaled.impact_law == TorsoServo(saturation="scale") and scaled.retraction.clearance == 0.03
    assert scaled.timestep == MujocoSettings().timestep and scaled.mu == MujocoSettings().mu


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("impact_law=zero", "'impact_law': 'zero' is no kind of this part; its kinds: servo, hold"),
        ("impact_law.saturation=bogus", "'impact_law.saturation': TorsoServo.saturation must be one of"),
        ("control_rate=300", "'control_rate': MujocoSettings: a control tick (1 / 300 Hz) must be a whole"),
        ("timestep=abc", "'timestep': 'abc' is not a valid float"),
        ("wings=1", "'wings': MujocoSettings has no field or part 'wings'; its fields: timestep"),
    ],
)
def test_bad_overrides_are_refused_as_the_callers_error(override, message):
    """The engine's settings raise their own error kind (EngineError), the range checks' message kept."""
    with pytest.raises(EngineError, match=re.escape(f"override {message}")):
        with_overrides(MujocoSettings(), [override], EngineError)
    with pytest.raises(EngineError, match="HeldTorques has no field or part 'saturation'; it has no fields"):
        with_overrides(MujocoSettings(), ["impact_law=hold", "impact_law.saturation=scale"], EngineError)
