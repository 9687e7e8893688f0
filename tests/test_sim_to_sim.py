"""lcw.studies.sim_to_sim: the friction sweep walks MuJoCo at each friction coefficient, and its table; the
script scripts/sim_to_sim.py walks with the MuJoCo settings of its options (--impact, --control-rate,
--engine-set) and refuses bad ones (exit status 2)."""

from __future__ import annotations

import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from checks import assert_usage_error, load_script

from lcw.controllers import controller
from lcw.engines import HeldTorques, MujocoSettings, SwingClearance, TorsoServo
from lcw.model import load_walker
from lcw.studies.sim_to_sim import friction_sweep, friction_table
from lcw.walks import WalkOptions


def test_the_friction_sweep_walks_each_coefficient():
    walker = load_walker()
    seen = []
    runs = friction_sweep(
        controller("hzd", walker),
        walker,
        WalkOptions(steps=1),
        (0.9, 1.2),
        on_run=lambda mu, run: seen.append((mu, run.steps)),
    )
    assert [mu for mu, _ in runs] == [0.9, 1.2] and seen == [(mu, r.steps) for mu, r in runs]
    (_, low), (_, high) = runs
    # the HZD's first step on each: the same controller, another ground, another walk
    assert low.steps == high.steps == 1 and low.period != high.period
    table = friction_table(runs).splitlines()
    assert len(table) == 4 and table[2].startswith("| 0.9 | 1 (walking") and table[3].startswith("| 1.2 |")


class _StoppedAtTheGapError(Exception):
    """Raised by the stand-in of the gap's walks with the MuJoCo settings they were given."""


def _settings_of(argv: list[str], monkeypatch) -> MujocoSettings:
    """The MuJoCo settings scripts/sim_to_sim.py walks with, for ``argv`` (its walks stood in for)."""
    import lcw.studies.sim_to_sim as study

    script = load_script("sim_to_sim.py")

    def gap(spec, walker, options, settings):
        raise _StoppedAtTheGapError(settings)

    monkeypatch.setattr(script, "controller_spec", lambda parser, args, walker: None)
    monkeypatch.setattr(study, "gap", gap)
    with pytest.raises(_StoppedAtTheGapError) as reached:
        script.main(argv)
    return reached.value.args[0]


def test_the_script_walks_with_its_engine_settings(monkeypatch):
    """--impact is the override impact_law=servo|hold, given before the --engine-set options; --control-rate
    before them too; without any, MuJoCo's defaults."""
    assert _settings_of([], monkeypatch) == MujocoSettings()
    held = MujocoSettings(impact_law=HeldTorques())
    assert _settings_of(["--impact", "hold"], monkeypatch) == held
    assert _settings_of(["--engine-set", "impact_law=hold"], monkeypatch) == held
    scaled = [
        "--impact",
        "hold",
        "--engine-set",
        "impact_law=servo",
        "--engine-set",
        "impact_law.saturation=scale",
    ]
    assert _settings_of(scaled, monkeypatch) == MujocoSettings(impact_law=TorsoServo(saturation="scale"))
    rate = ["--control-rate", "500", "--engine-set", "mu=0.6", "--engine-set", "retraction.clearance=0.03"]
    assert _settings_of(rate, monkeypatch) == MujocoSettings(
        control_rate=500.0, mu=0.6, retraction=SwingClearance(clearance=0.03)
    )


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--engine-set", "wings=1"], "--engine-set: override 'wings': MujocoSettings has no field or part"),
        (["--impact", "hold", "--engine-set", "impact_law.saturation=scale"], "HeldTorques has no field"),
        (["--engine-set", "impact_law.phase=never"], "TorsoServo.phase must be one of stance, time"),
        (["--control-rate", "300"], "--engine mujoco --control-rate 300: MujocoSettings: a control tick"),
    ],
)
def test_the_script_refuses_bad_engine_settings(argv, message, capsys):
    assert_usage_error(load_script("sim_to_sim.py").main, ["--no-sweep", *argv], message, capsys)
