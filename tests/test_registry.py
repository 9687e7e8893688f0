"""lcw.controllers.registry: three public controllers (hzd, rhc, default), each what it says; any other RHC
from its settings; unknown names refused."""

from __future__ import annotations

import pytest

from lcw.baselines.hzd import HZDGains
from lcw.controllers import (
    CONTROLLERS,
    DEFAULT_CONTROLLER,
    ControllerRef,
    controller,
    load_settings,
    rhc_controller,
    settings_controller,
)
from lcw.errors import ControllerError
from lcw.rhc import RHCController, RHCSettings, TwoStepHorizon


def test_the_public_controllers_are_the_baseline_the_paper_s_rhc_and_the_recommended_one(
    walker, default_gait
):
    assert set(CONTROLLERS) == {"hzd", "rhc", "default"} and DEFAULT_CONTROLLER == "default"
    rhc = controller("rhc", walker, gait=default_gait)
    default = controller("default", walker, gait=default_gait)
    assert rhc.settings == RHCSettings.paper() and default.settings == RHCSettings.recommended()
    assert (rhc.name, default.name) == ("rhc", "default") and rhc.source is None
    assert isinstance(default.build(walker), RHCController)
    hzd = controller("hzd", walker, overrides=["alpha=0.8"])
    assert hzd.settings == HZDGains(alpha=0.8) and hzd.gait is None


def test_an_rhc_of_any_settings_and_of_a_settings_file(walker, default_gait):
    settings = RHCSettings(horizon=TwoStepHorizon())
    spec = rhc_controller(settings, walker, name="mine", gait=default_gait, decisions=8)
    assert (
        spec.name == "mine" and spec.settings.decisions == 8 and spec.build(walker).settings == spec.settings
    )
    file = load_settings("rhc-p")
    spec = settings_controller(file, walker, gait=default_gait, overrides=["step_end.weight=0.5"])
    assert spec.name == "rhc-p" and spec.source == file.text and spec.settings.step_end.weight == 0.5
    assert spec.label.startswith(file.label)


def test_a_reference_builds_the_same_controller_again(walker):
    """A sweep's case names its controller by a ControllerRef: a name of the registry, or a settings file's
    text (so that a worker on another machine needs no file)."""
    ref = ControllerRef.named("rhc-p", overrides=("step_end.weight=0.5",))
    assert ref.source == load_settings("rhc-p").text
    spec = ref.spec()
    assert spec.name == "rhc-p" and spec.settings.step_end.weight == 0.5
    assert ControllerRef.of(spec) == ref and ref.columns()["controller"] == "rhc-p"
    assert ControllerRef.named("default").spec().settings == RHCSettings.recommended()
    with pytest.raises(ControllerError, match="unknown controller 'rhc-q'"):
        ControllerRef.named("rhc-q")


def test_unknown_names_are_refused(walker):
    with pytest.raises(ControllerError, match="unknown controller 'rhc-mn'; choose one of hzd, rhc, default"):
        controller("rhc-mn", walker)
    with pytest.raises(ControllerError, match="HZD controller has no decision instants"):
        controller("hzd", walker, decisions=4)
