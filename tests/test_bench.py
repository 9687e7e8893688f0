"""scripts/bench.py and its measurements (lcw.studies.bench_*): its options, a quick run's report, and the
goal ratios computed from a run's measurements. No timing is checked, only that each is measured."""

from __future__ import annotations

import importlib.util
import json
import math

import pytest
from checks import assert_usage_error, load_script

from lcw.studies.bench_goals import goal_ratios, realtime_limit

KEYS = (
    "realtime_factor",
    "hzd_realtime_factor",
    "decisions_per_simulated_second",
    "decision_time_median_s",
    "compiled_prediction_s",
)
MUJOCO_KEYS = ("mujoco_realtime_factor", "mujoco_loop_realtime_factor", "mujoco_bare_realtime_factor")


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--steps", "0"], "--steps: 0 must be >= 1"),
        (["--nonlinear-states", "-1"], "--nonlinear-states: -1 must be >= 1"),
        (["--profile-steps", "x"], "--profile-steps"),
        (["--torso-offset", "0.7"], "--torso-offset: 0.7 must be <= 0.5"),
        (["--sweep-repeat", "0"], "--sweep-repeat: 0 must be >= 1"),
        (["--command-rounds", "0"], "--command-rounds: 0 must be >= 1"),
        (["--controller", "rhc9"], "invalid choice"),
        (["--set", "wings=1"], "no field or part 'wings'"),
        (["--speed", "1"], "unrecognized arguments: --speed"),
    ],
)
def test_bad_options_are_usage_errors(argv, message, capsys):
    assert_usage_error(load_script("bench.py").main, argv + ["--no-pin"], message, capsys)


def test_a_json_path_that_cannot_be_written_is_a_usage_error(tmp_path, capsys):
    assert_usage_error(
        load_script("bench.py").main, ["--json", str(tmp_path), "--no-pin"], "--json: cannot write", capsys
    )


def test_a_quick_run_writes_every_measurement_of_the_goals(tmp_path, capsys):
    """One step per walk, one decision state for SLSQP, one round of the decision ratio: the report holds
    every key of the goal ratios, finite and positive, measured in this run, and the ratios printed are the
    ratios of those keys (MuJoCo's only where it is installed)."""
    out = tmp_path / "bench.json"
    argv = [
        "--steps",
        "1",
        "--nonlinear-states",
        "1",
        "--profile-steps",
        "1",
        "--ratio-rounds",
        "1",
        "--no-pin",
    ]
    assert load_script("bench.py").main([*argv, "--json", str(out)]) == 0
    printed = capsys.readouterr().out
    report = json.loads(out.read_text())
    mujoco = importlib.util.find_spec("mujoco") is not None
    for key in KEYS + (MUJOCO_KEYS if mujoco else ()):
        assert isinstance(report[key], float) and math.isfinite(report[key]) and report[key] > 0, key
    assert report["cpu"] == report["machine"]["cpu"] and report["cpu"]
    assert report["rhc_walk"]["steps"] == 1 and report["hzd_walk"]["steps"] == 1
    assert report["decisions_per_simulated_second"] == pytest.approx(
        report["rhc_walk"]["decisions"] / report["rhc_walk"]["simulated_s"]
    )
    (state,) = report["nonlinear_vs_qp"]["states"]
    for key in ("slsqp_grad", "slsqp_fd", "slsqp_warm"):
        assert state[f"{key}_evaluations"] >= 1 and state[f"{key}_time_s"] > 0
    ratios = {r["key"]: r for r in report["goal_ratios"]}
    assert set(ratios) == {"realtime_over_limit", "decision_over_prediction"} | (
        {"mujoco_over_bare", "mujoco_loop_over_bare"} if mujoco else set()
    )
    assert ratios["realtime_over_limit"]["value"] == pytest.approx(
        report["realtime_factor"] / realtime_limit(report)
    )
    assert ratios["decision_over_prediction"]["value"] == pytest.approx(
        report["decision_time_median_s"] / report["compiled_prediction_s"]
    )
    if mujoco:
        assert ratios["mujoco_over_bare"]["value"] == pytest.approx(
            report["mujoco_realtime_factor"] / report["mujoco_bare_realtime_factor"]
        )
        assert ratios["mujoco_loop_over_bare"]["value"] == pytest.approx(
            report["mujoco_loop_realtime_factor"] / report["mujoco_bare_realtime_factor"]
        )
        assert report["mujoco_loop_realtime_factor"] >= report["mujoco_realtime_factor"]
    for r in ratios.values():
        assert f"| {r['label']} | {r['value']:.3f} |" in printed
    assert f"(CPU: {report['cpu']}" in printed


def test_the_goal_ratios_follow_their_definitions():
    """realtime_limit = 1 / (1 / hzd + decisions per simulated second x median decision time); a ratio whose
    measurements are missing is left out; goal and aim are met on their side."""
    summary = {
        "realtime_factor": 40.0,
        "hzd_realtime_factor": 100.0,
        "decisions_per_simulated_second": 12.5,
        "decision_time_median_s": 4e-3,
        "compiled_prediction_s": 2.5e-3,
    }
    assert realtime_limit(summary) == pytest.approx(1.0 / (0.01 + 0.05))
    ratios = {r["key"]: r for r in goal_ratios(summary)}
    assert set(ratios) == {"realtime_over_limit", "decision_over_prediction"}
    over = ratios["realtime_over_limit"]
    assert over["value"] == pytest.approx(40.0 * 0.06) and over["meets_goal"] and over["meets_aim"]
    per = ratios["decision_over_prediction"]
    assert per["value"] == pytest.approx(1.6) and per["meets_goal"] and not per["meets_aim"]
    slow = goal_ratios(
        summary
        | {
            "mujoco_realtime_factor": 10.0,
            "mujoco_loop_realtime_factor": 40.0,
            "mujoco_bare_realtime_factor": 100.0,
        }
    )
    meets = {r["key"]: (r["value"], r["meets_goal"]) for r in slow if r["key"].startswith("mujoco")}
    assert meets == {"mujoco_over_bare": (0.1, False), "mujoco_loop_over_bare": (0.4, True)}
    assert goal_ratios({"hzd_realtime_factor": 100.0}) == []
