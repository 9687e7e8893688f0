"""lcw.cli: range-checked argparse types, the shared controller options, and the scripts
rejecting bad options without a traceback."""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from lcw.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    arguments_record,
    controller_names,
    number,
    positive_float,
    positive_int,
    write_json,
)
from lcw.controllers import CONTROLLERS

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


def test_number_ranges():
    assert positive_int("3") == 3
    assert positive_float("0.5") == 0.5
    assert number(float, -1.0, 1.0)("1.0") == 1.0
    assert number(float, 0.0, low_open=True, allow_inf=True)("inf") == float("inf")
    for parse, text, message in [
        (positive_int, "0", "must be >= 1"),
        (positive_int, "2.5", "not a valid int"),
        (positive_float, "0", "must be > 0.0"),
        (positive_float, "nan", "must be finite"),
        (number(float, -1.0, 1.0), "1.5", "must be <= 1.0"),
        (number(float), "inf", "must be finite"),
        (number(float, 0.0, low_open=True, allow_inf=True), "nan", "must be finite or inf"),
    ]:
        with pytest.raises(argparse.ArgumentTypeError, match=message):
            parse(text)


def test_every_script_takes_every_controller_name_and_settings_files():
    """One registry: --controller accepts the three public controllers, --settings a settings file or a
    shipped ablation, with --decisions and --set; with several controllers the files join the names."""
    for multiple in (False, True):
        p = argparse.ArgumentParser()
        add_controller_arguments(p, multiple=multiple)
        for name in CONTROLLERS:
            args = p.parse_args(["--controller", name, "--set", "a.b=1", "--set", "c=2"])
            controller_names(p, args)
            assert args.controller == ([name] if multiple else name)
            assert args.overrides == ["a.b=1", "c=2"]
        args = p.parse_args(["--settings", "rhc-p"])
        controller_names(p, args)
        assert args.controller == (["rhc-p"] if multiple else "rhc-p") and args.controller_given
        args = p.parse_args([])
        controller_names(p, args)
        assert args.controller == (["default"] if multiple else "default") and not args.controller_given
    p = argparse.ArgumentParser()
    add_controller_arguments(p, multiple=True)
    args = p.parse_args(["--controller", "hzd", "--settings", "rhc-p", "rhc-n"])
    controller_names(p, args)
    assert args.controller == ["hzd", "rhc-p", "rhc-n"]
    assert set(CONTROLLERS) == {"hzd", "rhc", "default"}
    for script in ("walk.py", "analyze.py", "disturb.py", "basin.py", "bench.py"):
        text = (SCRIPTS / script).read_text()
        assert "add_controller_arguments" in text and "sys.path" not in text, script


def test_json_never_holds_nan(tmp_path):
    out = tmp_path / "r.json"
    write_json(out, {"a": math.nan, "b": [1.0, math.inf], "c": {"d": 2}})
    assert json.loads(out.read_text()) == {"a": None, "b": [1.0, None], "c": {"d": 2}}


def test_the_command_line_is_recorded_as_json_holds_it(tmp_path):
    """A settings file read (an object) is recorded by its name, paths as strings: the JSON of a run whose
    command line read ``--settings`` is written."""
    from lcw.controllers import load_settings

    args = argparse.Namespace(out=tmp_path, steps=3, settings_files=[load_settings("rhc-p")], push=None)
    out = tmp_path / "r.json"
    write_json(out, {"settings": arguments_record(args)})
    assert json.loads(out.read_text())["settings"] == {
        "out": str(tmp_path),
        "steps": 3,
        "settings_files": ["rhc-p"],
        "push": None,
    }


@pytest.mark.parametrize(
    ("script", "argv", "message"),
    [
        ("analyze.py", ["--grid", "0"], "--grid: 0 must be >= 1"),
        ("analyze.py", ["--controller", "pid"], "invalid choice"),
        ("bench.py", ["--steps", "-2"], "--steps: -2 must be >= 1"),
        ("bench.py", ["--ratio-rounds", "0"], "--ratio-rounds: 0 must be >= 1"),
        ("basin.py", ["--offsets", "0", "--rates", "9"], "--rates: 9.0 must be <= 5.0"),
        (
            "basin.py",
            ["--offsets", "0", "--rates", "0", "--table", "b.csv"],
            "a sweep table is a Parquet file",
        ),
        (
            "gait_scan.py",
            ["--step-angle", "0.3", "--workers", "2", "--scheduler", "tcp://h:1"],
            "not allowed with",
        ),
        ("disturb.py", ["--controller", "rhc3"], "invalid choice"),
        ("walk.py", ["--settings", "rhc-n", "--set", "state.gain=0,2"], "PredictedState.gain"),
        ("walk.py", ["--settings", "no-such-file"], "--settings: no settings file 'no-such-file'"),
        ("walk.py", ["--settings", "rhc-n", "--controller", "hzd"], "leave out --controller hzd"),
        ("walk.py", ["--set", "state.bias_rate=1"], "PredictedState.bias_rate must be in"),
        ("walk.py", ["--set", "rescue.frequency=0"], "PathRescue.frequency out of range"),
        ("walk.py", ["--set", "rescue.torque_limit=-1"], "PathRescue.torque_limit out of range"),
        ("walk.py", ["--controller", "rhc", "--set", "disturbance.rate=1"], "no field or part 'disturbance'"),
        ("walk.py", ["--controller", "rhc", "--set", "wings=1"], "no field or part 'wings'"),
        ("walk.py", ["--controller", "hzd", "--decisions", "5"], "no decision instants"),
        ("analyze.py", ["--controller", "hzd", "--set", "alpha=2"], "alpha"),
        ("walk.py", ["--control-rate", "500"], "only the MuJoCo engine has a control rate"),
        ("sim_to_sim.py", ["--timesteps", "0.02"], "--timesteps: 0.02 must be <= 0.01"),
        ("sim_to_sim.py", ["--impact", "zero"], "--impact: invalid choice"),
        (
            "disturb.py",
            ["--controller", "rhc", "--scenario", "push", "--push-time", "5"],
            "--push-time 5 s is not",
        ),
    ],
)
def test_scripts_reject_bad_options(script, argv, message):
    proc = subprocess.run(
        [sys.executable, str(SCRIPTS / script), *argv], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 2, proc.stderr
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_the_sweep_options_name_their_default_table():
    for table, where, shown in [
        ("out/basin.parquet", None, "out/basin.parquet"),
        (None, "disturb.parquet in --out", "disturb.parquet in --out"),
    ]:
        p = argparse.ArgumentParser()
        add_sweep_arguments(p, table, where)
        assert f"(Parquet; default {shown})" in " ".join(p.format_help().split())


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--step-edge", "0:0.01"], "argument --step-edge: '0:0.01': a step edge's X must be > 0 m"),
        (["--step-edge", "1.5"], "argument --step-edge: '1.5' is not X:DH"),
        (["--step-edge", "1.5:0.4"], "DH must be within +-0.25 m"),
        (["--rough-ground", "0.5"], "argument --rough-ground: rough ground's sigma must be in [0, 0.1] m"),
        (["--block-width", "0.3"], "argument --block-width: only rough ground has it"),
        (
            ["--rough-ground", "0.01", "--block-width", "0"],
            "argument --block-width: the block width must be in",
        ),
        (
            ["--rough-ground", "0.01", "--ground-seed", "-1"],
            "argument --ground-seed: the ground's seed must be",
        ),
    ],
)
def test_bad_ground_options_name_their_option(argv, message, capsys):
    from checks import assert_usage_error, load_script

    assert_usage_error(load_script("walk.py").main, ["--no-viz", *argv], message, capsys)


def test_the_ground_options_make_the_runs_ground():
    from lcw.cli import add_disturbance_arguments, disturbances_from_args
    from lcw.model.ground import ROUGH_START, rough_ground, step_edges

    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=20)
    add_disturbance_arguments(p)
    argv = ["--step-edge", "0.5:0.02", "--step-edge", "1.2:-0.01", "--rough-ground", "0.01", "--steps", "4"]
    ground = disturbances_from_args(
        p, p.parse_args([*argv, "--block-width", "0.3", "--ground-seed", "2"])
    ).ground
    assert ground == step_edges([(0.5, 0.02), (1.2, -0.01)]).plus(rough_ground(0.01, 0.3, 2, length=6.0))
    assert ground.height_at(ROUGH_START - 1e-9) == pytest.approx(0.02)
    assert disturbances_from_args(p, p.parse_args([])).ground.level
