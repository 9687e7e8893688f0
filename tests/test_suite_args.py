"""lcw.cli.suite_args: the options of scripts/disturb.py give the settings of its two studies, by default the
studies' own defaults, and each option the field it names."""

from __future__ import annotations

import argparse
from dataclasses import replace

from lcw.analysis.disturbances import PUSH_POINTS
from lcw.cli.suite_args import add_suite_arguments, comparison_settings, suite_settings
from lcw.sim import SimulationOptions
from lcw.studies import comparison, disturbance_suite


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
