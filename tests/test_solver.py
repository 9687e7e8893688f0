"""The decision's Gauss-Newton (lcw.rhc.solver): its settings, and the stop of a mid-step decision that
finds the walker where the plan in force expected it, checked against the decision that always solves."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.controllers import profile
from lcw.errors import ControllerError
from lcw.rhc import ReferenceLegs, RHCController, SoftRows
from lcw.rhc.solver import GaussNewtonSettings, OnPlan
from lcw.sim import SimulationOptions


def test_the_stop_error_is_the_tolerance_or_a_multiple_of_the_planned_error():
    plain = GaussNewtonSettings()
    assert plain.stop_error(first=False, planned=1e-4) == plain.tolerance
    s = GaussNewtonSettings(on_plan=OnPlan(ratio=1.5, ceiling=1e-3, slack=0.0))
    assert s.stop_error(first=True, planned=1e-4) == s.tolerance  # a step's first decision always solves
    assert s.stop_error(first=False, planned=None) == s.tolerance  # no plan of this step yet
    assert s.stop_error(first=False, planned=1e-4) == pytest.approx(1.5e-4)
    assert s.stop_error(first=False, planned=1e-12) == s.tolerance
    assert s.stop_error(first=False, planned=2e-3) == s.tolerance  # far from the orbit: always solve
    assert s.stop_error(first=False, planned=math.nan) == s.tolerance
    slack = GaussNewtonSettings(on_plan=OnPlan(ratio=1.5, ceiling=1e-3, slack=1e-7))
    assert slack.stop_error(first=False, planned=1e-12) == pytest.approx(1.5e-12 + 1e-7, rel=1e-12)
    assert slack.stop_error(first=False, planned=1e-4) == pytest.approx(1.5e-4 + 1e-7)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"ratio": 0.5}, "ratio"),
        ({"ratio": math.inf}, "ratio"),
        ({"ceiling": 0.0}, "ceiling"),
        ({"ceiling": math.nan}, "ceiling"),
        ({"slack": -1e-9}, "slack"),
    ],
)
def test_bad_on_plan_settings_are_rejected(kwargs, field):
    with pytest.raises(ControllerError, match=f"OnPlan.{field}"):
        OnPlan(**kwargs)
    with pytest.raises(ControllerError, match="GaussNewtonSettings.on_plan"):
        GaussNewtonSettings(on_plan=1.01)


def _walk(walker, gait, on_plan, jumps=(), steps=3):
    """rhc-mn with the Gauss-Newton stop ``on_plan``, planning from the measured torso (``ReferenceLegs``) and
    weighing the first decision's torque change at 0.1: near-deadbeat plans, which make the comparison of the
    two solvers sharp (the default's own state estimate returns from small errors more slowly, by design:
    docs/model_belief.md)."""
    settings, _ = profile("rhc-mn")
    settings = replace(
        settings,
        solver=replace(settings.solver, on_plan=on_plan),
        state=ReferenceLegs(),
        torque_change=replace(settings.torque_change, weight=0.1),
    )
    ctl = RHCController(walker, gait, settings)
    q, dq = gait.q_plus.copy(), gait.dq_plus.copy()
    q[2] += 0.005
    dq[2] += 0.03
    res = simulate(walker, ctl, q, dq, steps, SimulationOptions(jumps=jumps))
    assert res.ok, res.message
    return ctl, res


def _torso_errors(gait, result):
    return np.array(
        [
            max(abs(s.q_post[2] - gait.torso_post[0]), abs(s.dq_post[2] - gait.torso_post[1]))
            for s in result.steps
        ]
    )


def test_a_decision_on_plan_keeps_it_and_lands_on_the_orbit_as_the_one_that_solves(walker, default_gait):
    """rhc-mn has a torque-change term, so its optimum is not at zero torso error and the 1e-8 tolerance
    never stops it: the plain solver makes a QP at every decision. With :class:`OnPlan` (the default profile's), most mid-step
    decisions of an undisturbed walk find the walker on plan and solve nothing; the walk converges onto the
    orbit as the plain one does (each step's torso error within 10x of it, below 1e-6 by the fourth step)."""
    plain, ref = _walk(walker, default_gait, None, steps=4)
    fast, run = _walk(walker, default_gait, OnPlan(), steps=4)
    assert all(d.iterations >= 1 for d in plain.decisions if d.index > 0)
    mid = [d for d in fast.decisions if d.index > 0]
    assert sum(d.iterations == 0 for d in mid) >= 0.8 * len(mid)
    assert sum(d.iterations for d in fast.decisions) <= 0.3 * sum(d.iterations for d in plain.decisions)
    e_ref, e_run = _torso_errors(default_gait, ref), _torso_errors(default_gait, run)
    np.testing.assert_array_less(e_run, np.maximum(10 * e_ref, 1e-7))
    assert e_ref[-1] < 1e-6 and e_run[-1] < 1e-6
    np.testing.assert_array_less(np.max([s.max_abs_torque for s in run.steps]), 150.0)


def test_a_push_makes_the_next_decision_solve_and_recovers_as_the_one_that_solves(walker, default_gait):
    """A 3 N s hip push at 0.3 s of step 1: the decision after it finds the torso far from the plan's
    prediction and solves; the walker is back on the orbit as fast as with the plain solver (each step's
    torso error within 3x of it: measured 1.2e-3 against 5.1e-4 one step after the push, then 3.9e-5
    against 5.8e-5)."""
    t_push = 0.3
    jump = Push("hip", 3.0, step=1, time=t_push).jump(walker)
    plain, ref = _walk(walker, default_gait, None, jumps=(jump,), steps=5)
    fast, run = _walk(walker, default_gait, OnPlan(), jumps=(jump,), steps=5)
    step1 = [d for d in fast.decisions if d.step == fast.decisions[0].step + 1]
    after = next(d for d in step1 if d.t - step1[0].t > t_push)
    assert after.iterations >= 1
    assert after.initial_error > 100 * max(d.predicted_error for d in step1 if d.t < after.t)
    e_ref, e_run = _torso_errors(default_gait, ref), _torso_errors(default_gait, run)
    assert e_ref[1] > 0.05  # the push matters
    np.testing.assert_array_less(e_run, 3 * e_ref + 1e-6)
    assert e_run[-1] < 1e-4


def _soft_settings(violated):
    """rhc-mn with the violated rows ``violated``, every step lasting the orbit's t_f (no step extension) and no
    rescue (its check re-plans at once after a push, with which the relaxed rows recover the push below too)."""
    settings, _ = profile("rhc-mn")
    return replace(
        settings, constraints=replace(settings.constraints, violated=violated), extension=None, rescue=None
    )


def test_soft_violated_rows_change_nothing_where_no_row_is_violated(walker, default_gait):
    """Softened violated rows (:attr:`lcw.rhc.PlanConstraints.violated`) act only on a Gauss-Newton step from
    a plan that violates a sample row: a walk from a small torso error, whose plans violate none, makes the
    same decisions bit for bit with and without them."""
    runs = []
    for violated in (None, SoftRows(linear=1e3)):
        ctl = RHCController(walker, default_gait, _soft_settings(violated))
        q, dq = default_gait.q_plus.copy(), default_gait.dq_plus.copy()
        q[2] += 0.005
        dq[2] += 0.03
        res = simulate(walker, ctl, q, dq, 3)
        assert res.ok, res.message
        runs.append(ctl.decisions)
    plain, soft = runs
    assert len(plain) == len(soft)
    for a, b in zip(plain, soft, strict=True):
        assert np.array_equal(a.p, b.p) and a.predicted_error == b.predicted_error


def test_soft_violated_rows_recover_a_push_the_relaxed_rows_cannot(walker):
    """A 16 N s backward push on the hip at 0.4 s of step 1, every step lasting the orbit's t_f, without the
    rescue's check (with the step extension or the check the relaxed rows recover it too). With violated rows relaxed to "no worse than
    now", every Gauss-Newton step after the push keeps the torque rows the plan in force already breaks,
    the decisions find no physical plan and the walker slips; with the rows kept at their bounds as soft rows
    of an exact penalty, the steps trade the violation away and the walker is back on its orbit within
    1e-3, every step physical and within 150 N m."""
    from lcw.analysis.recovery import run_push
    from lcw.controllers import controller

    spec = controller("rhc-mn", walker)
    z = spec.orbit(walker).z
    outcomes = []
    for violated in (None, SoftRows(linear=1e3)):
        settings = _soft_settings(violated)
        build = lambda w, s=settings: RHCController(w, spec.gait, s)  # noqa: E731
        outcomes.append(run_push(walker, build, z, Push("hip", -16.0, step=1, time=0.4), steps=8, tol=1e-3))
    relaxed, soft = outcomes
    assert not relaxed.recovered and relaxed.status != "walking"
    assert soft.recovered and soft.status == "walking"
    assert soft.peak_torque <= 150.0 + 1e-9
