"""The on-plan stop (lcw.rhc.supervisors.on_plan): the stop of a mid-step decision that finds the walker where
the plan in force expected it, checked against the decision that always solves."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.config import with_overrides
from lcw.errors import ControllerError
from lcw.rhc import OnPlan, ReferenceLegs, RHCController, RHCSettings, TorqueChange
from lcw.sim import SimulationOptions


def test_the_stop_error_is_a_multiple_of_the_planned_error_on_plan():
    s = OnPlan(ratio=1.5, ceiling=1e-3, slack=0.0)
    assert s.stop_error(first=True, planned=1e-4) is None  # a step's first decision always solves
    assert s.stop_error(first=False, planned=None) is None  # no plan of this step yet, or an early decision
    assert s.stop_error(first=False, planned=1e-4) == pytest.approx(1.5e-4)
    assert s.stop_error(first=False, planned=2e-3) == 0.0  # far from the orbit: always solve
    assert s.stop_error(first=False, planned=math.nan) == 0.0
    slack = OnPlan(ratio=1.5, ceiling=1e-3, slack=1e-7)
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


def _walk(walker, gait, on_plan, jumps=(), steps=3):
    """The recommended RHC with the Gauss-Newton stop ``on_plan``, planning from the measured torso
    (``ReferenceLegs``) and weighing the first decision's torque change at 0.1: near-deadbeat plans, which
    make the comparison of the two solvers sharp (the default's own state estimate returns from small errors
    more slowly, by design: docs/estimation.md)."""
    settings = RHCSettings.recommended()
    torque_change = replace(settings.part("torque_change"), weight=0.1)
    objective = tuple(torque_change if isinstance(t, TorqueChange) else t for t in settings.objective)
    settings = replace(settings, state=ReferenceLegs(), objective=objective)
    plain = with_overrides(settings, ["on_plan=none"])
    supervisors = plain.supervisors if on_plan is None else (on_plan, *plain.supervisors)
    settings = replace(settings, supervisors=supervisors)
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
    """The recommended RHC has a torque-change term, so its optimum is not at zero torso error and the
    1e-8 tolerance never stops it: the plain solver makes a QP at every decision. With :class:`OnPlan`
    (the default profile's), most mid-step decisions of an undisturbed walk find the walker on plan and solve
    nothing; the walk converges onto the orbit as the plain one does (each step's torso error within 10x of
    it, below 1e-6 by the fourth step)."""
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
