"""lcw.controllers.overrides: a ``"path=value"`` override changes exactly the field it names, and a bad one
is refused with an error naming it."""

from __future__ import annotations

import math

import pytest

from lcw.controllers import profile, with_overrides
from lcw.errors import ControllerError
from lcw.rhc import RHCSettings


def test_overrides_change_the_named_field_only():
    s = profile("rhc-o")[0]
    t = with_overrides(
        s, ["disturbance.rate=inf", "disturbance.median=true", "bumps.trust=0.2,0.4", "decisions=12"]
    )
    assert t.disturbance.rate == math.inf and t.disturbance.median and t.bumps.trust == (0.2, 0.4)
    assert t.decisions == 12 and t.disturbance.bound == s.disturbance.bound and t.weights == s.weights
    assert with_overrides(profile("rhc-r")[0], ["trigger=none"]).trigger is None
    assert (
        with_overrides(profile("rhc")[0], ["torque_change.midstep_weight=none"]).torque_change.midstep_weight
        is None
    )
    assert with_overrides(profile("rhc-mn")[0], ["extension.shorter="]).extension.shorter == ()  # nothing: ()


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("decisions", "not PATH=VALUE"),
        ("wings=1", "no field 'wings'"),
        ("disturbance.rate=1", "disturbance is None"),
        ("disturbance=1", "a part cannot be given as text"),
        ("decisions=0", "N_c must be an integer >= 1"),
        ("decisions=none", "cannot be none"),
        ("torque_change.weight=-1", "TorqueChange.weight out of range"),
        ("limits.u_max=5", "torque_margin 10.0 N m must be below u_max = 5.0"),
        ("weights=0,0", "not both 0"),
        ("solver.tolerance=abc", "'abc' is not a valid float"),
        ("bumps.trust=", "Bumps"),
    ],
)
def test_bad_overrides_are_refused(override, message):
    with pytest.raises(ControllerError, match=message):
        with_overrides(RHCSettings(), [override])
