"""lcw.studies.comparison: the suite's rows, its independent cases (a push row's bisection, a persistent row's
verdict) and scripts/disturb.py --suite on a tiny configuration."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest

from lcw.analysis.disturbances import Push
from lcw.analysis.recovery import run_push
from lcw.controllers import DEFAULT_CONTROLLER, ControllerRef
from lcw.sim import simulate
from lcw.studies.comparison import (
    Case,
    SuiteSettings,
    column_label,
    run_case,
    suite_cases,
    suite_context,
    suite_controllers,
    suite_rows,
)

HZD = ControllerRef("hzd")


def test_the_full_suite_has_the_rows_of_the_goals():
    rows = suite_rows(SuiteSettings(), 10.0)
    kinds = [r.kind for r in rows]
    assert [kinds.count(k) for k in ("push", "slope", "mass", "noise", "mixture")] == [12, 6, 4, 10, 3]
    assert {(r.point, r.direction, r.time) for r in rows if r.kind == "push"} == {
        (p, d, t) for p in ("hip", "torso") for d in (1.0, -1.0) for t in (0.1, 0.4, 0.7)
    }
    slopes = sorted(round(math.degrees(r.disturbances.slope)) for r in rows if r.kind == "slope")
    assert slopes == [-3, -2, -1, 1, 2, 3]
    mixtures = [r.disturbances for r in rows if r.kind == "mixture"]
    assert {
        (round(math.degrees(d.slope)), round(d.plant_torso_mass, 9), d.pushes[0].impulse) for d in mixtures
    } == {(1, 10.8, 3.0), (-1, 9.2, -3.0), (1, 9.2, 3.0)}
    assert all(d.noise.sigma_q == 1e-3 and d.pushes[0].step == 1 for d in mixtures)
    # the columns: hzd, rhc, rhc-p and the registry's default, once
    assert suite_controllers()[:3] == ("hzd", "rhc", "rhc-p") and DEFAULT_CONTROLLER in suite_controllers()
    assert len(set(suite_controllers())) == len(suite_controllers())
    assert column_label(DEFAULT_CONTROLLER) == DEFAULT_CONTROLLER == "default"
    refs = [ControllerRef("hzd", overrides=("x=1",)), ControllerRef("rhc")]
    cases = suite_cases(refs, rows)
    assert len(cases) == 2 * len(rows) and cases[0] == Case(refs[0], rows[0])
    # push times are for a 0.8 s step, scaled down for shorter ones only
    s = SuiteSettings()
    assert s.push_time(0.7, 0.828) == 0.7 and s.push_time(0.7, 0.6) == pytest.approx(0.525)


TINY = SuiteSettings(
    kinds=("push", "mass"),
    steps=8,
    push_points=("hip",),
    push_directions=("forward",),
    push_times=(0.4,),
    resolution=0.5,
    torso_masses=(9.0,),
)


def test_a_push_case_is_the_largest_push_recovered_within_the_torque_limit():
    row = suite_rows(TINY, 10.0)[0]
    r = run_case(Case(HZD, row), TINY)
    ctx = suite_context(HZD)
    value = r["value_Ns"]
    assert r["kind"] == "push" and r["passed"] is None and r["time_s"] == 0.4

    def within(mag: float) -> bool:
        o = run_push(
            ctx.walker, ctx.spec.build, ctx.z, Push("hip", mag, 1, 0.4), steps=TINY.steps, tol=TINY.tol
        )
        return o.recovered and o.peak_torque <= TINY.torque_limit

    # the bisection's bracket: recovered within the limit at the value, not half a newton second above it
    assert within(value) and not within(value + TINY.resolution)
    assert r["peak_torque_Nm"] <= TINY.torque_limit


def test_a_persistent_case_judges_the_walk_it_reports():
    row = suite_rows(TINY, 10.0)[1]
    r = run_case(Case(HZD, row), TINY)
    ctx = suite_context(HZD)
    # the same walk, simulated directly: the plant has the row's torso mass, the controller its nominal model
    plant = row.disturbances.plant(ctx.walker)
    assert plant.params.MT == 9.0
    q = np.array([ctx.z[0], -ctx.z[0], ctx.z[1]])
    res = simulate(plant, ctx.spec.build(ctx.walker), q, np.array(ctx.z[2:]), TINY.steps)
    last = res.steps[-1]
    assert r["status"] == res.status and r["steps_taken"] == len(res.steps)
    assert r["speed_m_per_s"] == pytest.approx(last.step_length / last.duration, rel=1e-9)
    assert r["peak_torque_Nm"] == pytest.approx(float(np.abs(res.trajectory.u).max()), rel=1e-9)
    change = np.abs(
        np.concatenate([res.steps[-1].q_post[[0, 2]], res.steps[-1].dq_post])
        - np.concatenate([res.steps[-2].q_post[[0, 2]], res.steps[-2].dq_post])
    ).max()
    assert r["settled"] == (change <= TINY.tol)
    speed_ok = abs(r["speed_m_per_s"] / ctx.speed - 1.0) <= TINY.speed_tolerance
    assert r["passed"] == (res.ok and r["peak_torque_Nm"] <= 150.0 and r["settled"] and speed_ok)


def test_disturb_script_runs_a_tiny_suite(tmp_path, capsys):
    path = Path(__file__).resolve().parents[1] / "scripts" / "disturb.py"
    spec = importlib.util.spec_from_file_location("disturb_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    argv = [
        "--suite",
        "--controller",
        "hzd",
        "--rows",
        "mass",
        "--steps",
        "3",
        "--out",
        str(tmp_path),
        "--json",
        str(tmp_path / "s.json"),
    ]
    assert module.main(argv) == 0
    text = capsys.readouterr().out
    assert "| disturbance | hzd |" in text and "| plant torso mass 12 kg |" in text
    assert "hzd: " in text and " of 4 cases passed (torso mass " in text
    assert (tmp_path / "disturb_suite.png").stat().st_size > 0
    data = json.loads((tmp_path / "s.json").read_text())
    assert len(data["cases"]) == 4 and data["table"]["controllers"] == ["hzd"]
    # the reduction alone, from the JSON: the same table
    table = text[text.index("| disturbance |") : text.index("Compact (README)")]
    assert module.main(["--suite", "--reduce", str(tmp_path / "s.json"), "--out", str(tmp_path)]) == 0
    assert table in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        module.main(["--suite", "--controller", "hzd", "--set", "alpha=3"])
    assert exc.value.code == 2
