"""The receding-horizon controller (lcw.rhc.controller) in closed loop with the full simulator, and the rows
of its decision problem (lcw.rhc.problem, lcw.rhc.terms)."""

from __future__ import annotations

import numpy as np
import pytest
from checks import assert_physical, hip_push, torso_errors

from lcw import simulate
from lcw.errors import ControllerError
from lcw.model import PhysicalLimits
from lcw.rhc import (
    Bumps,
    ContactRows,
    GuardRows,
    LeastSquaresQP,
    QPResult,
    ReferenceLegs,
    RHCController,
    RHCSettings,
    StepExtension,
    TorqueRows,
    TwoStepHorizon,
)


def test_decision_instants(walker, default_gait):
    ctl = RHCController(walker, default_gait, RHCSettings(decisions=4))
    g = default_gait
    ctl.start_step(1.0, g.q_plus, g.dq_plus)
    tau_c = g.step_time / 4
    times, t = [], 1.0
    while (t := ctl.next_update(t)) < 1.0 + 2 * g.step_time:
        times.append(t)
        ctl.update(t, g.q_plus, g.dq_plus)  # state does not matter for the schedule
    np.testing.assert_allclose(times, [1.0 + i * tau_c for i in range(1, 8)], atol=1e-12)
    # decisions only before the planned impact; the later instants only keep integration segments short
    assert [d.index for d in ctl.decisions] == [0, 1, 2, 3]


def test_on_the_orbit_the_walker_stays_on_it(walker, default_gait):
    g = default_gait
    ctl = RHCController(walker, g)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert max(torso_errors(g, res)) < 1e-6
    assert_physical(res)
    assert not any(d.failed for d in ctl.decisions)
    # on the orbit the plan is the designed one: p stays ~0
    assert max(np.max(np.abs(d.p)) for d in ctl.decisions) < 1e-5


@pytest.mark.parametrize("offset, rate", [(0.005, 0.03), (-0.005, -0.03), (0.005, -0.03), (-0.005, 0.03)])
def test_converges_from_the_corners_of_the_required_range(walker, default_gait, offset, rate):
    g = default_gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += offset
    dq0[2] += rate
    ctl = RHCController(walker, g)
    res = simulate(walker, ctl, q0, dq0, 2)
    assert res.ok, res.message
    errs = torso_errors(g, res)
    assert errs[-1] <= 1e-3 and errs[-1] < max(abs(offset), abs(rate))
    assert_physical(res)


def test_the_prediction_of_the_first_decision_is_what_happens(walker, default_gait):
    """Perfect tracking: the torso after the first impact is what the plan of the last decision predicted."""
    g = default_gait
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    dq0[2] += 0.1
    ctl = RHCController(walker, g)
    plans = []
    res = simulate(
        walker, ctl, q0, dq0, 1, on_step=lambda s: plans.append(ctl.plan.prediction)
    )  # before the next step
    assert res.ok
    plan = plans[0]  # the plan in force at the impact
    step = res.steps[0]
    np.testing.assert_allclose(plan.torso_plus[0], [step.q_post[2], step.dq_post[2]], atol=1e-6)


def test_qp_failures_keep_the_last_physical_plan_and_are_counted(walker, default_gait):
    g = default_gait
    ctl = RHCController(walker, g)
    calls = {"n": 0}
    qp, _ = ctl.model.qps(g.step_time)

    def failing(*args, **kwargs):
        calls["n"] += 1
        return QPResult(np.full(qp.n, np.nan), False, "PROXQP_MAX_ITER_REACHED", 1000, np.inf, np.inf, 0.0)

    qp.solve = failing
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    dq0[2] += 0.02  # off the orbit: every decision wants a QP
    res = simulate(walker, ctl, q0, dq0, 1)
    assert calls["n"] > 0
    failed = [d for d in ctl.decisions if d.failed and d.step == 0]
    assert failed and all("MAX_ITER" in d.status for d in failed)
    assert ctl.log.step_statistics(0)[1] == len(failed)
    # the plan in force stayed the warm start (p = 0 at the start of the step): the walker still walks
    assert res.ok
    assert all(np.max(np.abs(d.p)) < 1e-12 for d in ctl.decisions)


def test_unreachable_torque_bound_is_reported_not_hidden(walker, default_gait):
    """With u_max below what the orbit needs, no plan is physical: decisions fail and say so."""
    g = default_gait
    ctl = RHCController(walker, g, RHCSettings(limits=PhysicalLimits(u_max=40.0)))
    ctl.start_step(0.0, g.q_plus, g.dq_plus)
    d = ctl.decisions[-1]
    assert d.failed and "no physical plan" in d.status


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"decisions": 0}, "N_c must be an integer"),
        ({"horizon": 3}, "horizon must be a OneStepHorizon or TwoStepHorizon"),
        ({"weights": (0.0, 0.0)}, "not both 0"),
        ({"bumps": (0.1, 0.3)}, "bumps must be a Bumps"),
        ({"constraints": (TorqueRows(margin=200.0),)}, "margin 200.0 N m must be below u_max"),
        ({"constraints": (ContactRows(friction_margin=0.9),)}, "friction_margin 0.9 must be below mu"),
        ({"constraints": [TorqueRows()]}, "constraints must be a tuple of parts"),
        ({"estimators": (0.5,)}, r"estimators\[0\] must be a ModelEstimate"),
        ({"supervisors": (StepExtension(), StepExtension())}, "StepExtension appears twice"),
        ({"state": 0.5}, "state must be a MeasuredState or ReferenceLegs or PredictedState"),
    ],
)
def test_bad_settings_are_rejected(kwargs, message):
    with pytest.raises(ControllerError, match=message):
        RHCSettings(**kwargs)
    with pytest.raises(ControllerError, match="trust"):
        Bumps(trust=(0.1, -0.1))
    with pytest.raises(ControllerError, match="intermediate_weight"):
        TwoStepHorizon(intermediate_weight=-1.0)


def test_holding_the_end_velocity_lets_a_late_impact_happen(walker, default_gait):
    """A 1 N s forward hip push at mid-step. Past the planned impact, tracking the end velocity keeps the
    swing foot coming down at the planned rate (the end acceleration lifted it again after a graze, which the
    SciPy integrator's guard detection misses, and the plain RHC slipped there: docs/ablations.md); the
    walker lands with the foot coming down and is back on the orbit."""
    g = default_gait
    ctl = RHCController(walker, g, RHCSettings())  # the end velocity is held by default
    res = hip_push(walker, g, ctl, 1.0, 0.4, integrator="scipy")
    assert res.ok, res.message
    assert_physical(res)
    pre = res.steps[0]
    assert pre.dq_pre[0] + pre.dq_pre[1] >= GuardRows().min_approach_rate
    assert torso_errors(g, res)[-1] < 1e-3


def test_planning_from_the_reference_ignores_leg_noise_but_not_a_push(walker, default_gait):
    """ReferenceLegs: a decision with the legs within the threshold of the reference continues the
    reference (its leg state, continuous in value, rate and acceleration); beyond it, from the measurement."""
    from lcw.sim import SimulationOptions

    g = default_gait
    for noisy in (True, False):
        ctl = RHCController(walker, g, RHCSettings(state=ReferenceLegs()))
        t = g.step_time / 10  # the first mid-step decision instant
        run = simulate(walker, ctl, g.q_plus, g.dq_plus, 1, SimulationOptions(max_step_time=t))
        assert run.status == "no_impact" and run.trajectory.t[-1] == pytest.approx(t)
        q, dq = run.trajectory.q[-1].copy(), run.trajectory.dq[-1].copy()  # the true state at t
        z, v, a = ctl.reference.evaluate(t)
        if noisy:  # sensor-noise-sized leg errors: the plan continues the reference
            q[:2] += (1e-3, -1e-3)
            dq[:2] += (-1e-2, 1e-2)
            ctl.update(t, q, dq)
            z1, v1, a1 = ctl.reference.evaluate(t)
            np.testing.assert_allclose(z1, z, atol=1e-12)
            np.testing.assert_allclose(v1, v, atol=1e-12)
            np.testing.assert_allclose(a1, a, atol=1e-9)  # and the commanded acceleration is continuous
        else:  # a push-sized leg velocity error (above the threshold of 0.1 rad/s): from the measurement
            dq[0] += 0.3
            q_plan, dq_plan = ctl.planning_state(t, q, dq)
            np.testing.assert_array_equal(q_plan, q)
            np.testing.assert_array_equal(dq_plan, dq)


def test_rows_no_plan_in_the_trust_region_can_violate_are_dropped_without_changing_the_qp(
    walker, default_gait, rng
):
    """The screening of DecisionProblem.constraint_rows: every dropped row holds at random points of the
    trust-region box (it is implied by the box), the rows left in are not all implied, and the QP has the same
    solution with and without the dropped rows."""
    g = default_gait
    ctl = RHCController(walker, g)
    problems = []
    ctl.on_decision.append(lambda problem, P0: problems.append(problem))
    q0, dq0 = g.q_plus.copy(), g.dq_plus.copy()
    q0[2] += 0.03  # a perturbed first decision: the plan is far from P = 0
    ctl.start_step(0.0, q0, dq0)
    (problem,) = problems
    P, plan = ctl.plan.P, ctl.plan.prediction
    qp, _ = ctl.model.qps(g.step_time)
    C, lo, up, _ = problem.constraint_rows(plan, P, qp.n_in)
    n = P.shape[0]
    kept = np.linalg.norm(C[n:], axis=1) > 0
    C0, lo0, up0, _ = problem.constraint_rows(plan, P, qp.n_in, screen=False)  # the same rows, unscreened
    live0 = np.linalg.norm(C0[n:], axis=1) > 0
    dropped = live0 & ~kept
    assert dropped.sum() > 0.5 * live0.sum()  # most torque / contact rows are far from their bounds
    box_lo, box_up = lo[:n], up[:n]
    X = box_lo + (box_up - box_lo) * rng.uniform(size=(2000, n))
    X = np.vstack([X, box_lo, box_up])
    vals = X @ C0[n:][dropped].T
    assert np.all(vals >= lo0[n:][dropped] - 1e-12) and np.all(vals <= up0[n:][dropped] + 1e-12)
    A, b, w = problem.least_squares(plan, P)
    a = qp.solve(A, b, w, problem.regularization, C, lo, up)
    raw = LeastSquaresQP(qp.n, qp.n_in, eps_abs=1e-9, polish=False)  # ProxQP alone on the full row set
    r = raw.solve(A, b, w, problem.regularization, C0, lo0, up0)
    assert a.ok and r.ok
    np.testing.assert_allclose(a.x, r.x, rtol=1e-5, atol=1e-7)
