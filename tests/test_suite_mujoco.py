"""The disturbance suite's MuJoCo column (lcw.studies.comparison with SuiteEngine("mujoco")): its cases are
independent cases like lcw's, each the walk that lcw.walks.run_walk walks with the MuJoCo engine and the same
Disturbances, judged by the suite's rules; scripts/disturb.py --suite --engine mujoco says so in its table,
its sweep table and its JSON."""

from __future__ import annotations

import importlib.util
import json
import math
import pickle
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.analysis.disturbances import Disturbances, Push
from lcw.analysis.section import post_impact
from lcw.controllers import ControllerRef
from lcw.engines import MujocoEngine
from lcw.sim import SimulationOptions
from lcw.studies.comparison import (
    Case,
    SuiteEngine,
    SuiteSettings,
    nominal_walk,
    run_case,
    suite_context,
    suite_rows,
)
from lcw.studies.comparison_cases import case_result, sweep_cases
from lcw.sweeps import Sweep, SweepOptions, read_rows
from lcw.walks import WalkOptions, run_walk

DEFAULT = ControllerRef("default")
MUJOCO = SuiteEngine("mujoco")


def _walk(disturbances: Disturbances, steps: int):
    """The walk of ``walk.py --engine mujoco`` from the orbit (torso unperturbed) with ``disturbances``."""
    ctx = suite_context(DEFAULT)
    options = WalkOptions(steps=steps, torso_offset=0.0, torso_rate=0.0, disturbances=disturbances)
    report = run_walk(ctx.spec, ctx.walker, options, simulation=SimulationOptions(), engine=MujocoEngine())
    res = report.result
    assert res.engine == "mujoco"
    z = np.array([post_impact(r) for r in res.steps])
    return ctx, res, z, float(np.abs(res.trajectory.u).max())


@pytest.mark.parametrize(("deg", "passed"), [(1.0, True), (-1.5, False)])
def test_a_slope_row_on_mujoco_is_the_walk_run_walk_gives(deg, passed):
    """A slope row: walks its steps within the torque limit and settles (each step's post-impact state within
    tol of the one before from some step on) at a speed within 15 % of the orbit's; tol 0.1 here, since on
    MuJoCo the default's steps differ by a few 1e-2 undisturbed."""
    s = SuiteSettings(kinds=("slope",), slopes_deg=(deg,), steps=8, tol=0.1)
    (row,) = suite_rows(s, 10.0)
    r = run_case(Case(DEFAULT, row, MUJOCO), s)
    ctx, res, z, peak = _walk(Disturbances(slope=math.radians(deg)), s.steps)
    assert r["engine"] == "mujoco" and r["status"] == res.status and r["steps_taken"] == len(res.steps)
    assert r["peak_torque_Nm"] == peak
    change = np.abs(np.diff(np.vstack([ctx.z, z]), axis=0)).max(axis=1)
    settled = res.ok and bool(change[-1] <= s.tol)
    last = res.steps[-1]
    speed = last.step_length / last.duration
    assert r["settled"] == settled and r["speed_m_per_s"] == pytest.approx(speed, rel=1e-12)
    verdict = res.ok and peak <= s.torque_limit and settled and abs(speed / ctx.speed - 1.0) <= 0.15
    assert r["passed"] == verdict == passed


def test_a_push_cell_on_mujoco_is_the_envelope_of_the_walks_run_walk_gives():
    """A push cell at one phase, a grid of two impulses: the figure is the largest impulse with every grid
    impulse up to it recovered (back within tol of the orbit's z* from some step on to the end, every step
    walked, within the torque limit), each push the force over 5 ms that walk.py --push applies on MuJoCo."""
    s = SuiteSettings(
        kinds=("push",),
        steps=4,
        tol=0.6,
        push_points=("hip",),
        push_directions=("forward",),
        push_times=(0.4,),
        resolution=5.0,
        max_push=10.0,
    )
    (row,) = suite_rows(s, 10.0)
    r = run_case(Case(DEFAULT, row, MUJOCO), s)
    figure, first_failure = 0.0, None
    for impulse in (5.0, 10.0):
        ctx, res, z, peak = _walk(Disturbances(pushes=(Push("hip", impulse, 1, 0.4),)), s.steps)
        (jump,) = res.jumps
        assert jump.window > 0.0  # a force over a window, not lcw's jump
        err = np.abs(z - np.array(ctx.z)).max(axis=1)
        recovered = res.ok and bool(err[-1] <= s.tol) and peak <= s.torque_limit
        if not recovered:
            first_failure = impulse, res
            break
        figure = impulse
    (phase,) = r["phases"]
    assert r["value_Ns"] == phase["value_Ns"] == figure == 5.0  # the first recovers, the second does not
    assert first_failure is not None and phase["failed_at_Ns"] == first_failure[0]
    assert phase["failure"] == f"{first_failure[1].status} in step {len(first_failure[1].steps)}"


def test_the_undisturbed_walk_on_mujoco_says_why_the_orbit_rows_fail():
    """The suite logs the undisturbed walk on its engine: on lcw's it stays on the orbit, on MuJoCo (today) it
    walks but the post-impact states stay far from the rigid orbit's z*."""
    s = SuiteSettings(steps=4)
    lcw, mujoco = nominal_walk(DEFAULT, s), nominal_walk(DEFAULT, s, MUJOCO)
    assert lcw["engine"] == "lcw" and lcw["walked"] and lcw["section_error"] <= s.tol
    assert mujoco["engine"] == "mujoco" and mujoco["walked"] and mujoco["steps_taken"] == 4
    ctx, res, z, peak = _walk(Disturbances(), 4)
    assert mujoco["section_error"] == float(np.abs(z[-1] - np.array(ctx.z)).max())
    assert mujoco["peak_torque_Nm"] == peak


def test_mujoco_cases_through_the_sweep_are_the_direct_runs_and_name_their_engine(tmp_path):
    s = SuiteSettings(kinds=("mass", "step-up"), steps=3, torso_masses=(9.0,), step_ups=(0.01,))
    s = replace(s, ground_positions=(0.3,))
    rows = suite_rows(s, 10.0)
    cases = [Case(DEFAULT, row, MUJOCO) for row in rows]
    swept = sweep_cases(cases, s)
    assert pickle.loads(pickle.dumps(swept)) == swept  # to worker processes
    assert swept[0].parameters()["engine"] == "mujoco" and swept[0].parameters()["control_rate_Hz"] == 1000.0
    lcw_key = sweep_cases([Case(DEFAULT, rows[0])], s)[0].parameters()
    assert lcw_key["engine"] == "lcw" and lcw_key != swept[0].parameters()  # a case per engine
    table = tmp_path / "suite.parquet"
    with Sweep(SweepOptions(table=table, progress=False)) as sweep:
        sweep.run(swept)
    back = [case_result(r) for r in read_rows(table)]
    direct = [run_case(c, s) for c in cases]
    plain = [{k: v for k, v in r.items() if k != "wall_time_s"} for r in direct]
    assert [{k: v for k, v in r.items() if k != "wall_time_s"} for r in back] == plain
    assert all(r["engine"] == "mujoco" for r in back)
    # the step up is a box of the MuJoCo model: its edge 0.3 m past step 2's stance foot
    walk = _walk(Disturbances(ground=_ground(s, rows[1])), s.steps)[1]
    assert direct[1]["status"] == walk.status and direct[1]["steps_taken"] == len(walk.steps)


def _ground(s: SuiteSettings, row):
    from lcw.model.ground import step_edges

    ctx = suite_context(DEFAULT)
    k, d, h = row.edge
    return step_edges([(int(k) * ctx.speed * ctx.step_time + d, h)])


def _script(name: str):
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"_script_{name}", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def test_disturb_script_runs_a_tiny_suite_on_mujoco(tmp_path, capsys):
    """With its engine settings: named in the tables, the sweep table's columns and the JSON, and taken back
    from the JSON by the reduction."""
    module = _script("disturb")
    argv = "--suite --controller default --engine mujoco --control-rate 500 --rows push --points hip "
    argv += "--directions forward --push-times 0.4 --resolution 1 --max-push 1 --steps 2"
    argv += f" --engine-set impact_law.saturation=scale --out {tmp_path} --json {tmp_path / 's.json'}"
    assert module.main(argv.split()) == 0
    text = capsys.readouterr().out
    label = "mujoco (500 Hz control, impact_law.saturation=scale)"
    assert f"disturbance suite on {label}: 1 rows x 1 controllers = 1 cases" in text
    assert f"default undisturbed on {label}: walks 2 steps" in text
    assert f"| disturbance (engine: {label}) | default |" in text
    assert f"| engine: {label} | default |" in text
    data = json.loads((tmp_path / "s.json").read_text())
    assert data["engine"]["name"] == "mujoco" and data["engine"]["control_rate_Hz"] == 500.0
    assert data["engine"]["overrides"] == ["impact_law.saturation=scale"]
    assert data["engine"]["mujoco_settings"]["control_rate"] == 500.0
    assert data["engine"]["mujoco_settings"]["impact_law"]["saturation"] == "scale"
    assert data["table"]["engine"] == label and data["cases"][0]["engine"] == "mujoco"
    assert data["nominal"]["default"]["engine"] == "mujoco"
    (row,) = read_rows(tmp_path / "disturb.parquet")
    assert row["engine"] == "mujoco" and row["control_rate_Hz"] == 500.0
    assert row["engine_overrides"] == ["impact_law.saturation=scale"]
    # the reduction alone takes the engine from the JSON
    assert module.main(["--suite", "--reduce", str(tmp_path / "s.json"), "--out", str(tmp_path)]) == 0
    assert f"| engine: {label} | default |" in capsys.readouterr().out
