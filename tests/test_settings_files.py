"""lcw.controllers.settings_files: the RHC configured in TOML, and the ablations lcw ships as settings files:
every one reads back to the settings it was written from, sets what its comment says, keeps the designed
orbit, and a bad file is refused with the key named."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lcw.analysis.section import post_impact, to_section
from lcw.config import codec
from lcw.controllers import SettingsFile, ablations, load_settings, write_settings
from lcw.errors import ConfigError
from lcw.rhc import (
    DisturbanceObserver,
    EventTrigger,
    FreeStepEnd,
    FullStateGuess,
    ImpactEstimator,
    LookAhead,
    ModelEstimator,
    PredictedState,
    ReferenceLegs,
    RHCController,
    RHCSettings,
    TorqueChange,
    TorsoMassEstimator,
    TwoStepHorizon,
)
from lcw.sim import simulate

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def test_the_ablations_are_the_steps_from_the_paper_s_rhc():
    assert {"rhc2", "rhc-r", "rhc-o", "rhc-s", "rhc-a", "rhc-at", "rhc-n", "rhc-p", "rhc-pl", "rhc-m"} <= set(
        ablations()
    )
    assert "rhc" not in ablations() and "default" not in ablations()  # the public ones are code


def test_each_ablation_sets_what_its_comment_says():
    get = {name: load_settings(name).settings for name in ablations()}
    p = get["rhc-p"]
    assert p.step_end == FreeStepEnd(weight=0.3) and isinstance(p.first_guess, FullStateGuess)
    assert p.part("look_ahead") == LookAhead(weight=1.0, transition_weight=0.0) and p.tracking.limits is None
    assert get["rhc-pl"].tracking.limits is not None
    n = get["rhc-n"]
    assert n.state == PredictedState(gain=(0.0, 0.3)) and n.tracking.frequency == 15.0
    assert n.part("torque_change") == TorqueChange(weight=0.1, midstep_weight=1.0)
    s = get["rhc2-s"]
    assert isinstance(s.horizon, TwoStepHorizon) and s.estimators == (
        DisturbanceObserver(shifted_start=True),
    )
    assert get["rhc-at"].estimators == (TorsoMassEstimator(adapt_tracking=True),)
    assert get["rhc-a"].estimators == (TorsoMassEstimator(),)
    r = get["rhc-r"]
    assert r.supervisors == (EventTrigger(interval=0.01),) and isinstance(r.state, ReferenceLegs)
    m = get["rhc-m"]
    assert m.estimators == (ModelEstimator(),) and m.target is not None and m.step_end == p.step_end
    recommended = RHCSettings.recommended()
    # a quarter of rhc-m's rate, and the impact estimate (which learns only from impacts that last)
    assert recommended.estimators == (ModelEstimator(rate=(0.0025, 0.125)), ImpactEstimator())
    assert recommended.target == m.target and recommended.first_guess == m.first_guess


@pytest.mark.parametrize("name", ["rhc", "default", *ablations()])
def test_every_settings_file_reads_back_to_its_settings(tmp_path, name):
    settings = {"rhc": RHCSettings.paper(), "default": RHCSettings.recommended()}.get(name)
    settings = settings or load_settings(name).settings
    path = write_settings(settings, tmp_path / f"{name}.toml", label=f"the {name} settings")
    file = load_settings(path)
    assert file.settings == settings and file.name == name and file.label == f"the {name} settings"


@pytest.mark.parametrize("name", ablations())
def test_every_ablation_keeps_the_designed_orbit(walker, default_gait, name):
    """From the designed post-impact state every ablation walks a step back onto it (to 1e-6 rad, rad/s): on
    the orbit P = 0, no estimate moves and no part acts."""
    g = default_gait
    ctl = RHCController(walker, g, load_settings(name).settings)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 1)
    assert res.ok, res.message
    np.testing.assert_allclose(post_impact(res.steps[0]), to_section(g.q_plus, g.dq_plus), atol=1e-6)
    assert all(abs(d.disturbance) < 1e-6 for d in ctl.decisions)
    assert all(abs(d.torso_mass - walker.params.MT) < 1e-6 for d in ctl.decisions)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("decisions = 0", r"bad.toml: the number of decisions per step N_c must be an integer"),
        ("wings = 1", r"bad.toml: wings: RHCSettings has no field 'wings'"),
        ("[tracking]\nfrequency = 'fast'", r"bad.toml: tracking.frequency: a number is needed, got 'fast'"),
        (
            '[[supervisors]]\ntype = "StepExtension"\nthreshold = -1',
            r"supervisors\[0\]: StepExtension.threshold",
        ),
        ("[[supervisors]]\nthreshold = 1", r"supervisors\[0\]: name its class with type"),
        ('[[supervisors]]\ntype = "Nope"', r"supervisors\[0\].type: unknown settings class 'Nope'"),
        ('[state]\ntype = "StepExtension"', r"bad.toml: RHCSettings.state must be a MeasuredState"),
        ("weights = 1", r"weights: an array is needed"),
        ("decisions = [", r"bad.toml: not TOML"),
    ],
)
def test_a_bad_file_is_refused_with_the_key_named(tmp_path, text, message):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message):
        load_settings(path)


def test_a_missing_file_names_the_ablations():
    with pytest.raises(ConfigError, match="no settings file 'nothing.toml'.*rhc-p"):
        load_settings("nothing.toml")


def test_a_part_of_one_s_own_is_named_with_its_module(tmp_path):
    """A class outside lcw in a settings file: ``type = "module:Class"``, written and read back."""
    settings = RHCSettings(supervisors=(EventTrigger(interval=0.02),))
    data = codec.to_data(settings)
    data["supervisors"][0]["type"] = "lcw.rhc.supervisors.trigger:EventTrigger"
    file = SettingsFile.parse("own", codec.dumps(data))
    assert file.settings == settings
    assert dataclasses.replace(settings, decisions=9) != file.settings


def test_walk_takes_a_settings_file(tmp_path):
    """scripts/walk.py --settings FILE walks the RHC of the file; with --controller default it is refused."""
    path = write_settings(RHCSettings(decisions=5), tmp_path / "five.toml", label="five decisions")
    out = tmp_path / "walk.json"
    cmd = [sys.executable, str(SCRIPTS / "walk.py"), "--no-viz", "--steps", "2", "--settings", str(path)]
    proc = subprocess.run([*cmd, "--json", str(out)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    report = json.loads(out.read_text())
    assert report["params"]["controller"] == "five" and report["params"]["decisions"] == 5
    bad = subprocess.run([*cmd, "--controller", "default"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "leave out --controller default" in bad.stderr


def test_walk_writes_a_controller_s_settings(tmp_path):
    """--write-settings: the default controller's settings with an override, written to a file that reads back
    to them; the HZD has none to write (a usage error)."""
    from lcw.config import with_overrides

    path = tmp_path / "mine.toml"
    cmd = [sys.executable, str(SCRIPTS / "walk.py"), "--write-settings", str(path)]
    proc = subprocess.run([*cmd, "--set", "rescue.frequency=20"], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    file = load_settings(path)
    assert file.settings == with_overrides(RHCSettings.recommended(), ["rescue.frequency=20"])
    assert file.label == "RHC, recommended" and file.name == "mine"
    bad = subprocess.run([*cmd, "--controller", "hzd"], capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "has no RHC settings" in bad.stderr
