"""lcw.profiles: the named RHC profiles are the settings their notes describe, and they keep the orbit."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lcw import profiles
from lcw.errors import ControllerError
from lcw.poincare import to_section
from lcw.rhc import RHCSettings

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def test_the_bases():
    assert profiles.profile("rhc") == (RHCSettings(), "RHC (N_c = 10)")
    rhc2, label = profiles.profile("rhc2", decisions=8)
    assert rhc2.horizon == 2 and rhc2.family.end_parameters and rhc2.decisions == 8
    assert label == "RHC, 2-step horizon with free step end"


@pytest.mark.parametrize("name", sorted(profiles.PROFILES))
def test_every_profile_is_its_base_with_options_on(name):
    settings, label = profiles.profile(name)
    kind = profiles.PROFILES[name]
    base = profiles.base_settings(kind.base)
    assert settings != base and label.startswith(profiles.BASES[kind.base].format(decisions=10) + ", ")
    assert settings.horizon == base.horizon and settings.decisions == base.decisions


def test_the_profiles_set_what_their_notes_say():
    p, label = profiles.profile("rhc-p")
    assert p.family.end_parameters and p.end_weight == 0.3 and p.next_step_weight == 1.0
    assert p.full_state_first_guess and p.tracking.limits is None
    assert label == "RHC (N_c = 10), free step end (end weight 0.3, next-step weight 1)"
    assert profiles.profile("rhc-pl")[0].tracking.limits is not None
    n = profiles.profile("rhc-n", gain=0.5)[0]
    assert n.state_estimate and n.estimate_gain == (0.0, 0.5) and n.midstep_torque_weight == 1.0
    assert n.torque_weight == 0.1 and n.tracking.frequency == 15.0
    s = profiles.profile("rhc2-s")[0]
    assert s.horizon == 2 and s.disturbance_observer and s.best_first_start and not s.disturbance_median
    assert profiles.profile("rhc-at")[0].adapt_tracking and not profiles.profile("rhc-a")[0].adapt_tracking
    r = profiles.profile("rhc-r", parts=("hold",))[0]
    assert r.hold_end_velocity and r.check_interval == 0.0 and not r.plan_from_reference
    assert r.tracking.limits is None


@pytest.mark.parametrize(
    ("name", "options", "message"),
    [
        ("rhc-q", {}, "unknown RHC profile 'rhc-q'"),
        ("rhc-p", {"gain": 1.0}, "profile 'rhc-p'.*gain"),
        ("rhc", {"gain": 1.0}, "takes no options"),
        ("rhc-n", {"gain": 2.0}, "estimate_gain out of range"),
        ("rhc-r", {"parts": ("limits", "wings")}, "unknown robust parts"),
        ("rhc-pl", {"limits": False}, "profile 'rhc-pl'"),
    ],
)
def test_bad_profiles_are_refused(name, options, message):
    with pytest.raises(ControllerError, match=message):
        profiles.profile(name, **options)


def test_analyze_certifies_a_profile_on_the_designed_orbit(default_gait, tmp_path):
    """scripts/analyze.py on the noise profile: the same fixed point as the gait's (the profile leaves the
    orbit alone), and a stable step-to-step map (all Poincare multipliers inside the unit circle)."""
    out = tmp_path / "rhc-n.json"
    proc = subprocess.run(
        [sys.executable, str(SCRIPTS / "analyze.py"), "--controller", "rhc-n", "--no-basin", "--json", str(out)],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    z = to_section(default_gait.q_plus, default_gait.dq_plus)
    np.testing.assert_allclose(report["fixed_point"], z, atol=1e-6)
    assert report["dominant"] < 1.0
