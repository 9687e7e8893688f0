"""lcw.controllers.profiles and the registry: the named RHC profiles are the settings their docs describe
and keep the designed orbit."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lcw.analysis.section import to_section
from lcw.controllers import CONTROLLERS, PROFILES, controller, profile
from lcw.errors import ControllerError
from lcw.rhc import (
    DisturbanceObserver,
    EventTrigger,
    FreeStepEnd,
    FullStateGuess,
    OneStepHorizon,
    PathRescue,
    PredictedState,
    ReferenceLegs,
    RHCSettings,
    TwoStepHorizon,
)

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def test_the_bases():
    assert profile("rhc") == (RHCSettings(), "RHC (N_c = 10)")
    rhc2, label = profile("rhc2", decisions=8)
    assert isinstance(rhc2.horizon, TwoStepHorizon) and rhc2.step_end == FreeStepEnd() and rhc2.decisions == 8
    assert label == "RHC, 2-step horizon with free step end (N_c = 8)"
    assert set(CONTROLLERS) == {"hzd", *PROFILES}


def test_the_profiles_set_what_their_docs_say():
    p = profile("rhc-p")[0]
    assert p.step_end.weight == 0.3 and p.horizon == OneStepHorizon(look_ahead=p.horizon.look_ahead)
    assert p.horizon.look_ahead.weight == 1.0 and isinstance(p.first_guess, FullStateGuess)
    assert p.tracking.limits is None and profile("rhc-pl")[0].tracking.limits is not None
    n = profile("rhc-n")[0]
    assert n.state == PredictedState(gain=(0.0, 0.3)) and n.torque_change.midstep_weight == 1.0
    assert n.torque_change.weight == 0.1 and n.tracking.frequency == 15.0
    s = profile("rhc2-s")[0]
    assert isinstance(s.horizon, TwoStepHorizon) and s.disturbance == DisturbanceObserver(shifted_start=True)
    assert (
        profile("rhc-at")[0].torso_mass.adapt_tracking and not profile("rhc-a")[0].torso_mass.adapt_tracking
    )
    r = profile("rhc-r")[0]
    assert r.tracking.hold_end_velocity and r.trigger.interval == 0.01 and isinstance(r.state, ReferenceLegs)
    assert r.tracking.limits is not None
    m, mn = profile("rhc-m")[0], profile("rhc-mn")[0]
    assert mn.model.rate == (0.0025, 0.125) and m.model.rate == (
        0.01,
        0.5,
    )  # a quarter of rhc-m's, against noise
    assert mn.model == dataclasses.replace(m.model, rate=mn.model.rate) and mn.retarget == m.retarget
    assert mn.extension.shorter == (0.1,) and mn.extension.extra == (0.1, 0.2, 0.3, 0.4)
    assert (
        mn.state == PredictedState(gain=(0.0, 0.3), bias_rate=0.5) and mn.constraints.guard_clearance == 0.01
    )
    assert mn.torque_change.weight == 0.3 and mn.torque_change.midstep_weight == 0.3
    assert mn.rescue == PathRescue(check=EventTrigger(interval=0.005, threshold=(0.02, 0.2)))
    assert mn.trigger is None
    assert mn.rescue.torque_limit is None and mn.rescue.frequency == 15.0  # saturated at the plans' u_max


def test_unknown_names_are_refused(walker):
    with pytest.raises(ControllerError, match="unknown RHC profile 'rhc-q'"):
        profile("rhc-q")
    with pytest.raises(ControllerError, match="unknown controller 'pid'"):
        controller("pid", walker)


@pytest.mark.parametrize("name", ["rhc-n", "rhc-p", "rhc2-s"])
def test_every_profile_is_checked_when_built(walker, default_gait, name):
    """Each profile builds a controller on the walker's designed gait."""
    spec = controller(name, walker, gait=default_gait)
    assert spec.build(walker).settings == PROFILES[name].settings


def test_analyze_certifies_a_profile_on_the_designed_orbit(default_gait, tmp_path):
    """scripts/analyze.py on the noise profile: the same fixed point as the gait's (the profile leaves the
    orbit alone), and a stable step-to-step map (all Poincare multipliers inside the unit circle)."""
    out = tmp_path / "rhc-n.json"
    proc = subprocess.run(
        [
            sys.executable,
            str(SCRIPTS / "analyze.py"),
            "--controller",
            "rhc-n",
            "--no-basin",
            "--json",
            str(out),
        ],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    z = to_section(default_gait.q_plus, default_gait.dq_plus)
    np.testing.assert_allclose(report["fixed_point"], z, atol=1e-6)
    assert report["dominant"] < 1.0
