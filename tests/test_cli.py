"""lcw.cli: range-checked argparse types, and the scripts rejecting bad options without a traceback."""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

from lcw import profiles
from lcw.cli import number, positive_float, positive_int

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


@pytest.mark.parametrize(
    ("script", "argv", "message"),
    [
        ("analyze.py", ["--grid", "0"], "--grid: 0 must be >= 1"),
        ("analyze.py", ["--controller", "pid"], "invalid choice"),
        ("bench.py", ["--steps", "-2"], "--steps: -2 must be >= 1"),
        ("basin.py", ["--offsets", "0", "--rates", "9"], "--rates: 9.0 must be <= 5.0"),
        ("disturb.py", ["--controller", "rhc3"], "invalid choice"),
        ("disturb.py", ["--estimate-gain", "2"], "--estimate-gain: 2.0 must be <= 1.0"),
        ("disturb.py", ["--disturbance-rate=-inf"], "--disturbance-rate: '-inf' must be finite or inf"),
        (
            "disturb.py",
            ["--controller", "rhc", "--scenario", "push", "--push-time", "5"],
            "--push-time 5 s is not",
        ),
    ],
)
def test_scripts_reject_bad_options(script, argv, message):
    proc = subprocess.run(
        [sys.executable, str(SCRIPTS / script), *argv], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_script_controller_names_cover_the_rhc_variants():
    sys.path.insert(0, str(SCRIPTS))
    try:
        import _common
    finally:
        sys.path.remove(str(SCRIPTS))
    assert set(_common.CONTROLLERS) == {"hzd", "rhc", "rhc2"}
    assert set(_common.ALL_CONTROLLERS) == {"hzd", "rhc", "rhc2", *profiles.PROFILES}
