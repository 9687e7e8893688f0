"""lcw.studies.comparison: the suite's rows, its independent cases (a push row's bisection, a persistent row's
verdict) and scripts/disturb.py --suite on a tiny configuration."""

from __future__ import annotations

import importlib.util
import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from lcw.analysis.section import to_section
from lcw.controllers import DEFAULT_CONTROLLER, ControllerRef
from lcw.sim import SimulationOptions, simulate
from lcw.studies.comparison import (
    KINDS,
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
    assert tuple(dict.fromkeys(kinds)) == KINDS
    counts = [kinds.count(k) for k in KINDS]
    assert counts == [4, 16, 12, 15, 3, 8, 3, 4, 16, 16]
    assert {(r.point, r.direction) for r in rows if r.kind == "push"} == {
        (p, d) for p in ("hip", "torso") for d in (1.0, -1.0)
    }
    # at least 8 phases over 0.05-0.75 s of a 0.8 s step
    s = SuiteSettings()
    assert len(s.push_times) >= 8 and min(s.push_times) == 0.05 and max(s.push_times) == 0.75
    slopes = sorted(math.degrees(r.disturbances.slope) for r in rows if r.kind == "slope")
    assert slopes == pytest.approx([x / 2 for x in range(-8, 9) if x])
    masses = sorted(r.disturbances.plant_torso_mass for r in rows if r.kind == "mass")
    assert masses == [7 + x / 2 for x in range(13) if x != 6]
    assert {r.disturbances.noise.sigma_q for r in rows if r.kind == "noise"} == {1e-3, 3e-3, 5e-3}
    mixtures = [r.disturbances for r in rows if r.kind == "mixture"]
    assert {
        (round(math.degrees(d.slope)), round(d.plant_torso_mass, 9), d.pushes[0].impulse) for d in mixtures
    } == {(1, 10.8, 3.0), (-1, 9.2, -3.0), (1, 9.2, 3.0)}
    assert all(d.noise.sigma_q == 1e-3 and d.pushes[0].step == 1 for d in mixtures)
    # a push during a speed change: in the change's step and in the step after, both ways
    speed = [r for r in rows if r.kind == "speed-push"]
    assert {r.speed for r in speed} == {((0, 0.8), (2, 1.2)), ((0, 1.2), (2, 0.8))}
    assert {r.disturbances.pushes[0].step for r in speed} == {2, 3}
    double = [r.disturbances.pushes for r in rows if r.kind == "double-push"]
    assert all([p.step for p in pushes] == [1, 2] for pushes in double)
    trains = [r.disturbances.pushes for r in rows if r.kind == "push-train"]
    assert all(
        [p.step for p in pushes] == list(range(1, 11))
        and len({(p.point, p.impulse, p.time) for p in pushes}) == 1
        for pushes in trains
    )
    # a single step down or up, at four positions of step 2
    ground = [r for r in rows if r.kind in ("step-down", "step-up")]
    assert {r.edge[0] for r in ground} == {2} and {r.edge[1] for r in ground} == {0.1, 0.3, 0.5, 0.7}
    assert sorted({r.edge[2] for r in ground}) == [-0.05, -0.03, -0.02, -0.01, 0.005, 0.01, 0.02, 0.03]
    assert all((r.edge[2] < 0) == (r.kind == "step-down") for r in ground)
    assert len({r.key for r in rows}) == len(rows)
    # the columns: hzd, rhc, rhc-p and the registry's default, once
    assert suite_controllers()[:3] == ("hzd", "rhc", "rhc-p") and DEFAULT_CONTROLLER in suite_controllers()
    assert len(set(suite_controllers())) == len(suite_controllers())
    assert column_label(DEFAULT_CONTROLLER) == DEFAULT_CONTROLLER == "default"
    refs = [ControllerRef("hzd", overrides=("x=1",)), ControllerRef("rhc")]
    cases = suite_cases(refs, rows)
    assert len(cases) == 2 * len(rows) and cases[0] == Case(refs[0], rows[0])
    # push times are for a 0.8 s step, scaled down for shorter ones only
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
RHC = ControllerRef("rhc")
PHASES = replace(TINY, steps=6, push_times=(0.25, 0.55), resolution=1.0, max_push=8.0)


def _script(name: str):
    path = Path(__file__).resolve().parents[1] / "scripts" / f"{name}.py"
    spec = importlib.util.spec_from_file_location(f"{name}_script", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_a_push_phase_of_the_suite_is_the_push_walk_py_places_by_hand(tmp_path, capsys):
    row = suite_rows(PHASES, 10.0)[0]
    r = run_case(Case(RHC, row), PHASES)
    assert r["kind"] == "push" and r["passed"] is None and r["nominal_times_s"] == [0.25, 0.55]
    assert [p["time_s"] for p in r["phases"]] == [0.25, 0.55]  # a 0.8 s step: the phases as given
    low = r["phases"][r["phase"]]
    assert r["value_Ns"] == low["value_Ns"] == min(p["value_Ns"] for p in r["phases"])
    walk = _script("walk")
    ctx = suite_context(RHC)

    def by_hand(impulse: float, time: float) -> dict:
        out = tmp_path / f"walk_{impulse:g}_{time:g}.json"
        argv = ["--controller", "rhc", "--push", f"hip:{impulse:g}:1:{time:g}", "--torso-offset", "0"]
        argv += ["--torso-rate", "0", "--steps", str(PHASES.steps), "--no-viz", "--json", str(out)]
        argv += ["--out", str(tmp_path)]
        walk.main(argv)
        capsys.readouterr()
        return json.loads(out.read_text())

    phase = r["phase"]
    t = PHASES.push_times[phase]
    # the first impulse that failed at the phase of the minimum fails by hand, in the same way
    failed = by_hand(low["failed_at_Ns"], t)
    status, _, step = low["failure"].partition(" in step ")
    if step:  # the simulator stopped the walk
        assert failed["status"] == status and len(failed["steps"]) == int(step)
    elif status.startswith("peak "):  # above the torque limit
        assert failed["peak_torque"] > PHASES.torque_limit
    else:  # not back on the orbit
        last = failed["steps"][-1]
        z = to_section(np.array(last["q_post"]), np.array(last["dq_post"]))
        assert float(np.abs(z - np.array(ctx.z)).max()) > PHASES.tol
    # the figure itself walks by hand: every step within the limit, back on the orbit
    if low["value_Ns"] > 0.0:
        ok = by_hand(low["value_Ns"], t)
        assert ok["status"] == "walking" and len(ok["steps"]) == PHASES.steps
        last = ok["steps"][-1]
        z = to_section(np.array(last["q_post"]), np.array(last["dq_post"]))
        assert float(np.abs(z - np.array(ctx.z)).max()) <= PHASES.tol
        assert ok["peak_torque"] <= PHASES.torque_limit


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
    module = _script("disturb")
    argv = [
        "--suite",
        "--controller",
        "hzd",
        "--rows",
        "push",
        "mass",
        "double-push",
        "--points",
        "hip",
        "--directions",
        "forward",
        "--push-times",
        "0.4",
        "--resolution",
        "1",
        "--max-push",
        "2",
        "--steps",
        "3",
        "--out",
        str(tmp_path),
        "--json",
        str(tmp_path / "s.json"),
    ]
    assert module.main(argv) == 0
    text = capsys.readouterr().out
    assert "| disturbance (engine: lcw) | hzd |" in text and "| plant torso mass 12 kg |" in text
    assert "hzd: " in text and " of 15 cases passed (pushes: the reference; torso mass " in text
    assert "| push hip forward | hzd |" in text  # the envelope, phase by phase
    assert (tmp_path / "disturb_suite.png").stat().st_size > 0
    data = json.loads((tmp_path / "s.json").read_text())
    assert len(data["cases"]) == 16 and data["table"]["controllers"] == ["hzd"]
    assert data["cases"][0]["phases"][0]["time_s"] == 0.4
    # the reduction alone, from the JSON: the same table
    table = text[text.index("| disturbance (engine: lcw) |") : text.index("Compact (README)")]
    assert module.main(["--suite", "--reduce", str(tmp_path / "s.json"), "--out", str(tmp_path)]) == 0
    assert table in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        module.main(["--suite", "--controller", "hzd", "--set", "alpha=3"])
    assert exc.value.code == 2


def test_a_ground_case_is_the_walk_walk_py_places_by_hand():
    """A step-down row: the edge 0.3 m ahead of step 2's stance foot on the controller's orbit (two of its
    step lengths from the first stance foot), judged as the noise rows; the same walk simulated directly on
    that ground. The default walks a 2 cm step down there, the paper's RHC does not (its trailing foot does
    not lift off after the impact)."""
    from lcw.model.ground import step_edges

    s = replace(SuiteSettings(kinds=("step-down",)), step_downs=(0.02,), ground_positions=(0.3,), steps=8)
    (row,) = suite_rows(s, 10.0)
    assert row.edge == (2, 0.3, -0.02)
    results = {}
    for ref in (ControllerRef("default"), RHC):
        ctx = suite_context(ref)
        r = run_case(Case(ref, row), s)
        x = 2 * ctx.speed * ctx.step_time + 0.3
        q = np.array([ctx.z[0], -ctx.z[0], ctx.z[1]])
        res = simulate(
            ctx.walker,
            ctx.spec.build(ctx.walker),
            q,
            np.array(ctx.z[2:]),
            s.steps,
            SimulationOptions(ground=step_edges([(x, -0.02)])),
        )
        assert r["status"] == res.status and r["steps_taken"] == len(res.steps)
        assert r["passed"] == (res.ok and r["peak_torque_Nm"] <= 150.0)
        results[ref.name] = r
    assert results["default"]["passed"] and not results["rhc"]["passed"]
    assert results["rhc"]["status"] == "no_liftoff"
