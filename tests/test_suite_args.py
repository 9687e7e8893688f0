"""lcw.cli.suite_args: the options of scripts/disturb.py give the settings of its two studies, by default the
studies' own defaults, and each option the field it names; --engine, --control-rate and --engine-set the
suite's engine (a field of each case, in its columns and the JSON), and what the engine cannot run is refused
before any walk (exit status 2)."""

from __future__ import annotations

import argparse
import importlib.util
import json
import re
from dataclasses import replace
from pathlib import Path

import pytest

from lcw.analysis.disturbances import PUSH_POINTS
from lcw.cli.suite_args import add_suite_arguments, comparison_settings, suite_engine, suite_settings
from lcw.engines import mujoco_model
from lcw.errors import EngineError
from lcw.sim import SimulationOptions
from lcw.studies import comparison, disturbance_suite
from lcw.studies.suite_settings import SuiteEngine


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_suite_arguments(parser)
    return parser.parse_args(argv)


def test_the_defaults_are_the_studies_defaults():
    args = _parse([])
    args.steps, args.noise_seeds = 15, 1  # what disturb.py gives them without --suite
    assert suite_settings(args) == disturbance_suite.SuiteSettings()
    # but the order of the push points: the script's rows start with the torso's, as PUSH_POINTS does
    assert comparison_settings(_parse(["--suite"])) == replace(
        comparison.SuiteSettings(), push_points=PUSH_POINTS
    )


def test_each_option_sets_its_field():
    args = _parse(
        "--tol 0.002 --torque-limit 120 --resolution 0.25 --max-push 50 --push-start 1 --points hip "
        "--directions backward --no-limited --push-step 1 --push-time 0.3 --mass-error 0.1 --slope-deg 1 3 "
        "--noise 0.001 0 --integrator scipy".split()
    )
    args.steps, args.noise_seeds = 4, 2
    assert suite_settings(args) == disturbance_suite.SuiteSettings(
        steps=4,
        tol=0.002,
        torque_limit=120.0,
        resolution=0.25,
        max_push=50.0,
        push_start=1.0,
        points=("hip",),
        directions=("backward",),
        limited=False,
        push_step=1,
        push_time=0.3,
        mass_error=0.1,
        slope_deg=(1.0, 3.0),
        noise=(0.001, 0.0),
        noise_seeds=2,
        simulation=SimulationOptions(integrator="scipy"),
    )
    args = _parse(
        "--suite --rows mass noise push-train --steps 4 --tol 0.002 --torque-limit 120 --points torso "
        "--directions forward --push-times 0.2 0.5 --resolution 0.25 --max-push 50 --push-scan minimum "
        "--unlimited --noise-seeds 2 --integrator compiled".split()
    )
    assert comparison_settings(args) == comparison.SuiteSettings(
        kinds=("mass", "noise", "push-train"),
        steps=4,
        tol=0.002,
        torque_limit=120.0,
        push_points=("torso",),
        push_directions=("forward",),
        push_times=(0.2, 0.5),
        resolution=0.25,
        max_push=50.0,
        push_scan="minimum",
        unlimited=True,
        seeds=2,
        simulation=SimulationOptions(integrator="compiled"),
    )


def test_the_engine_options_give_the_suites_engine(monkeypatch):
    assert suite_engine(_parse(["--suite"])) == SuiteEngine() == SuiteEngine("lcw", None)
    # MuJoCo's check stands in for the package here: the options are what is tested
    monkeypatch.setattr(mujoco_model, "import_mujoco", lambda: None)
    assert suite_engine(_parse("--suite --engine mujoco".split())) == SuiteEngine("mujoco", 1000.0)
    engine = suite_engine(_parse("--suite --engine mujoco --control-rate 500".split()))
    assert engine == SuiteEngine("mujoco", 500.0) and engine.mujoco_settings().substeps == 2
    assert engine.columns() == {"engine": "mujoco", "control_rate_Hz": 500.0}
    assert SuiteEngine().columns() == {"engine": "lcw", "control_rate_Hz": None}


def _no() -> None:
    """MuJoCo's check, standing in for the package (the options are what is tested)."""


def test_the_engine_set_options_are_part_of_each_case(monkeypatch):
    """--engine-set, in order, after --control-rate: the engine builds MuJoCo with them; a case with them
    has other columns (so --resume tells it from one without), a case without them the columns it had; the
    JSON records them, and --reduce reads back the same engine from the recorded options."""
    monkeypatch.setattr(mujoco_model, "import_mujoco", _no)
    from lcw.cli import arguments_record
    from lcw.controllers import ControllerRef
    from lcw.engines import HeldTorques, MujocoSettings, TorsoServo
    from lcw.studies.comparison_cases import SuiteCase

    args = _parse("--suite --engine mujoco --engine-set impact_law.saturation=scale".split())
    engine = suite_engine(args)
    assert engine == SuiteEngine("mujoco", 1000.0, ("impact_law.saturation=scale",))
    assert engine.build().settings == MujocoSettings(impact_law=TorsoServo(saturation="scale"))
    assert engine.columns() == {
        "engine": "mujoco",
        "control_rate_Hz": 1000.0,
        "engine_overrides": ["impact_law.saturation=scale"],
    }
    assert engine.label == "mujoco (1000 Hz control, impact_law.saturation=scale)"
    recorded = engine.as_dict()
    assert recorded["overrides"] == ["impact_law.saturation=scale"]
    assert recorded["mujoco_settings"]["impact_law"]["saturation"] == "scale"
    assert recorded["mujoco_settings"]["impact_law"]["type"] == "TorsoServo"
    reread = argparse.Namespace(**json.loads(json.dumps(arguments_record(args))))
    assert suite_engine(reread, check=False) == engine
    plain = suite_engine(_parse("--suite --engine mujoco".split()))
    row = comparison.suite_rows(comparison.SuiteSettings(kinds=("slope",)), 10.0)[0]
    cases = [SuiteCase(ControllerRef("rhc"), row, comparison.SuiteSettings(), e) for e in (plain, engine)]
    without, with_ = (c.parameters() for c in cases)
    assert "engine_overrides" not in without and with_["engine_overrides"] == ["impact_law.saturation=scale"]
    assert {k: v for k, v in with_.items() if k != "engine_overrides"} == without
    held = suite_engine(
        _parse("--suite --engine mujoco --control-rate 500 --engine-set impact_law=hold".split())
    )
    assert held.mujoco_settings() == MujocoSettings(control_rate=500.0, impact_law=HeldTorques())


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        ("--suite --control-rate 500", "--control-rate: only the MuJoCo engine has a control rate"),
        ("--suite --engine lcw --control-rate 500", "--control-rate: only the MuJoCo engine"),
        ("--suite --engine lcw --engine-set mu=1", "--engine-set mu=1: only the MuJoCo engine has these"),
        ("--suite --engine mujoco --engine-set mu=0", "--engine-set: override 'mu': MujocoSettings.mu must"),
        ("--suite --engine mujoco --integrator scipy", "--integrator: it chooses lcw's simulator's"),
        ("--suite --engine mujoco --control-rate 300", "--engine mujoco --control-rate 300: MujocoSettings"),
    ],
)
def test_engine_options_the_suite_cannot_run_are_refused(argv, says, monkeypatch):
    monkeypatch.setattr(mujoco_model, "import_mujoco", lambda: None)
    with pytest.raises(EngineError, match=re.escape(says)):
        suite_engine(_parse(argv.split()))


def test_the_suite_on_mujoco_without_mujoco_is_refused(monkeypatch):
    def missing():
        raise EngineError("the MuJoCo engine needs the mujoco package")

    monkeypatch.setattr(mujoco_model, "import_mujoco", missing)
    with pytest.raises(EngineError, match=r"^--engine mujoco: the MuJoCo engine needs the mujoco package"):
        suite_engine(_parse("--suite --engine mujoco".split()))


@pytest.mark.parametrize(
    ("argv", "says"),
    [
        ("--suite --control-rate 500", "--control-rate: only the MuJoCo engine has a control rate"),
        ("--suite --engine mujoco --integrator compiled", "--integrator"),
        ("--suite --engine mujoco --control-rate 300", "must be a whole number of MuJoCo steps"),
        ("--engine mujoco", "--engine/--control-rate/--engine-set: only the comparison suite (--suite)"),
        ("--control-rate 1000", "--engine/--control-rate/--engine-set: only the comparison suite (--suite)"),
        ("--engine-set mu=0.6", "--engine/--control-rate/--engine-set: only the comparison suite (--suite)"),
        ("--suite --reduce {json} --engine mujoco", "--reduce takes the engine its suite's JSON ran on"),
        ("--suite --reduce {json} --engine-set mu=0.6", "--reduce takes the engine its suite's JSON ran on"),
        ("--suite --engine-set mu=0.6", "--engine-set mu=0.6: only the MuJoCo engine has these settings"),
        (
            "--suite --engine mujoco --engine-set wings=1",
            "--engine-set: override 'wings': MujocoSettings has no",
        ),
        (
            "--suite --engine mujoco --engine-set impact_law.saturation=bogus",
            "--engine-set: override 'impact_law.saturation': TorsoServo.saturation must be one of",
        ),
        ("--suite --engine mujoco", "--engine mujoco: no MuJoCo here"),
    ],
)
def test_disturb_py_refuses_them_before_any_walk(argv, says, tmp_path, monkeypatch, capsys):
    """Exit status 2 and the message, up front: each case of these would fail (or walk on the wrong engine)
    in a worker otherwise."""

    def missing():
        raise EngineError("no MuJoCo here")

    monkeypatch.setattr(mujoco_model, "import_mujoco", missing if argv == "--suite --engine mujoco" else _no)
    suite = tmp_path / "s.json"
    suite.write_text(json.dumps({"settings": {}, "cases": []}))
    path = Path(__file__).resolve().parents[1] / "scripts" / "disturb.py"
    spec = importlib.util.spec_from_file_location("disturb_script", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(SystemExit) as exc:
        module.main([*argv.format(json=suite).split(), "--out", str(tmp_path)])
    assert exc.value.code == 2 and says in capsys.readouterr().err
