"""lcw.rhc.schedule: the check instants up to a decision, as the simulator meets them one after the other, and
the legs' tracking-error condition of the check in its compiled form (lcw.kernels.polynomial.legs_off); what
the supervisors watch (lcw.rhc.supervisors.Watch) and the check instants the RHC hands the simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw.errors import ControllerError
from lcw.kernels.polynomial import legs_off
from lcw.rhc import EventTrigger, OnPlan, PathRescue, PlanCheck, RHCController, RHCSettings, StepExtension
from lcw.rhc.schedule import DecisionSchedule, legs_off_reference
from lcw.rhc.supervisors import NEVER, SupervisorBase, Watch


def _one_by_one(schedule: DecisionSchedule, t: float, t_k: float, i: int) -> tuple[list[float], float]:
    """The instants next_update returns from t, each from the last, up to the first decision after i or the
    first instant past the planned impact."""
    out = []
    overdue = {t_k + schedule.t_f + d for d in schedule.overdue}
    while True:
        t = schedule.next_update(t, t_k, i)
        k = schedule.decision_index(t, t_k)
        if (k is not None and k > i) or t in overdue:
            return out, t
        out.append(t)


@pytest.mark.parametrize(
    ("step_time", "decisions", "intervals", "overdue"),
    [
        (0.8, 10, (0.005,), ()),
        (0.8, 10, (), ()),
        (0.93, 7, (0.005, 0.0125), ()),
        (0.7, 10, (0.01, 0.004), ()),
        (1.2, 3, (0.08,), ()),
        (0.8, 10, (0.005,), (0.002,)),
        (0.93, 7, (0.005, 0.0125), (0.03, 0.002)),
    ],
)
def test_the_check_instants_are_those_next_update_returns_one_after_the_other(
    step_time, decisions, intervals, overdue
):
    schedule = DecisionSchedule(step_time, decisions, intervals, overdue)
    for t_k in (0.0, 0.8, 17.353):
        tau = step_time / decisions
        starts = [(t_k, 0), (t_k + tau, 1), (t_k + 2.5 * tau, 2), (t_k + step_time - 0.01, decisions - 1)]
        starts += [(t_k + step_time + 0.3, decisions - 1), (t_k + 3 * tau, 1)]  # late; a decided instant
        starts += [(t_k + step_time, decisions), (t_k + step_time + 0.001, decisions)]  # just past the impact
        for t, i in starts:
            assert schedule.checks(t, t_k, i) == _one_by_one(schedule, t, t_k, i)


def test_the_instants_past_the_planned_impact_come_once_each():
    schedule = DecisionSchedule(0.8, 10, (), (0.002,))
    t_k = 1.6
    assert schedule.next_update(t_k + 0.72, t_k, 9) == pytest.approx(t_k + 0.8)  # the decision instant first
    assert schedule.next_update(t_k + 0.8, t_k, 10) == pytest.approx(t_k + 0.802)
    assert schedule.next_update(t_k + 0.802, t_k, 10) == pytest.approx(t_k + 0.88)  # then every tau_c again
    assert schedule.overdue_after(t_k + 0.802, t_k) == math.inf
    assert DecisionSchedule(0.8, 10).overdue_after(t_k, t_k) == math.inf


def test_the_compiled_condition_is_legs_off_reference(walker, default_gait, rng):
    # At states around the thresholds, in every component, before and past the reference's end: the same
    # verdict as the Python condition (the same operations).
    rhc = RHCController(walker, default_gait)
    g = default_gait
    rhc.start_step(0.0, g.q_plus, g.dq_plus)
    law = rhc.law(0.0)
    ref = law.reference
    args = (np.ascontiguousarray(ref.coefficients), ref.t0, ref.eta, law.settings.end_fade)
    seen = set()
    for t in np.concatenate([rng.uniform(0.0, g.step_time, 30), [g.step_time + 0.05]]):
        z, v, _ = law.reference_state(t)
        for threshold in ((0.02, 0.2), (0.0, 0.0), (math.inf, math.inf), (0.01, math.inf)):
            for _ in range(20):
                x = np.concatenate([z, [0.4], v, [1.0]])
                k = rng.integers(0, 4)
                x[[0, 1, 3, 4][k]] += rng.choice([-1, 1]) * threshold[k // 2] * rng.choice([0.5, 1.0, 1.5])
                python = legs_off_reference(law, t, x[:3], x[3:], threshold)
                assert legs_off(*args, t, x, threshold[0], threshold[1]) == python
                seen.add(python)
    assert seen == {True, False}


def test_what_the_supervisors_watch():
    check = PlanCheck(interval=0.005, threshold=(0.02, 0.2), min_remaining=0.15)
    assert (
        check.watch()
        == Watch((0.02, 0.2), 0.15)
        == EventTrigger(threshold=(0.02, 0.2), min_remaining=0.15).watch()
    )
    for part in (OnPlan(), StepExtension(), PathRescue()):
        assert part.watch() is NEVER  # they never decide between decision instants

    class Mine(SupervisorBase):
        def between(self, rhc, *, t, q, dq):
            return None

    assert Mine().watch() is None  # a between of its own, no watch: called at every check instant
    for kwargs, field in (
        (dict(threshold=(0.02, -1.0)), "threshold"),
        (dict(threshold=(0.02,)), "threshold"),
        (dict(threshold=(0.02, math.nan)), "threshold"),
        (dict(min_remaining=-0.1), "min_remaining"),
        (dict(min_remaining=math.inf), "min_remaining"),
    ):
        with pytest.raises(ControllerError, match=f"Watch.{field} out of range"):
            Watch(**kwargs)


def test_the_rhc_hands_its_check_instants_with_the_smallest_threshold_in_force(walker, default_gait):
    # Two watching supervisors: at each instant the smaller threshold of those whose min_remaining holds
    # there; none late in the step; nothing in a rescued step; None with a supervisor that does not say.
    g = default_gait
    parts = (EventTrigger(interval=0.01, threshold=(0.05, 0.1), min_remaining=0.1), PlanCheck(interval=0.004))
    rhc = RHCController(walker, g, RHCSettings(supervisors=parts))
    rhc.start_step(0.0, g.q_plus, g.dq_plus)
    tau = g.step_time / rhc.settings.decisions
    checks = rhc.checks(0.0)
    assert checks is not None and checks.until == pytest.approx(tau)
    schedule = rhc.model.schedule()
    assert checks.times.tolist() == schedule.checks(0.0, 0.0, 0)[0]
    late = rhc.checks(g.step_time - 1.5 * tau)
    assert late is not None
    for when, (times, limits) in (
        ("early", (checks.times, checks.thresholds)),
        ("late", (late.times, late.thresholds)),
    ):
        for t, limit in zip(times, limits, strict=True):
            remaining = g.step_time - t
            expected = [math.inf, math.inf]
            for part in parts:
                if remaining >= part.min_remaining:
                    expected = [min(expected[0], part.threshold[0]), min(expected[1], part.threshold[1])]
            assert limit.tolist() == expected, (when, t)
    assert np.all(np.isinf(late.thresholds[-1]))  # within min_remaining of both: no decision there
    rhc.state = rhc.state.rescued(_a_path_law(rhc))
    assert np.all(np.isinf(rhc.checks(0.0).thresholds))

    class Mine(SupervisorBase):
        def between(self, rhc, *, t, q, dq):
            return None

    other = RHCController(walker, g, RHCSettings(supervisors=(PlanCheck(), Mine())))
    other.start_step(0.0, g.q_plus, g.dq_plus)
    assert other.checks(0.0) is None


def _a_path_law(rhc):
    return PathRescue().law(rhc.model.walker, rhc.model.orbit_path(10), rhc.model.u_max)


def test_the_check_limits_are_the_smallest_threshold_in_force():
    from lcw.rhc.schedule import check_limits

    times = np.array([0.1, 0.5, 0.75])
    remaining = 0.8 - times
    watches = [((0.02, 0.2), 0.1), ((0.01, 0.1), 0.5), ((math.inf, math.inf), 0.0)]
    limits = check_limits(times, remaining, watches)
    np.testing.assert_array_equal(limits, [[0.01, 0.1], [0.02, 0.2], [math.inf, math.inf]])
    assert check_limits(times, remaining, []).shape == (3, 2) and np.all(
        np.isinf(check_limits(times, remaining, []))
    )
