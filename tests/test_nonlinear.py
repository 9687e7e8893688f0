"""Eq. (20) solved by SLSQP on the nonlinear prediction (lcw.rhc.nonlinear), checked against the controller's
own solver and against finite differences.

The decision problems are those of the default controller (``default``) walking two steps from its orbit with
the torso off by (0.03 rad, 0.2 rad/s), captured with its ``on_decision`` hook: the first decision of step 0
(a large correction), a mid-step one, and the first decisions of steps 1 and 2.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.section import from_section
from lcw.controllers import controller
from lcw.errors import ControllerError
from lcw.rhc.nonlinear import (
    FALLEN_MERIT,
    START_FALLS,
    STOPPED,
    NonlinearProgram,
    merit_gradient,
    merit_of,
    solve_nonlinear,
)
from lcw.rhc.qp import LeastSquaresQP
from lcw.rhc.solver import gauss_newton

DECISIONS = (0, 1, 10, 20)
"""Which decisions of the captured walk are compared: steps 0 (first and second decision), 1 and 2 (first)."""


@pytest.fixture(scope="module")
def captured(walker):
    """The controller and every decision (problem, start P) of a two-step ``default`` walk."""
    spec = controller("default", walker)
    ctrl = spec.build(walker)
    decisions: list[tuple] = []
    ctrl.on_decision.append(lambda problem, P: decisions.append((problem, np.array(P, dtype=float))))
    q, dq = from_section(spec.z_guess + np.array([0.0, 0.03, 0.0, 0.0, 0.2]))
    result = simulate(walker, ctrl, q, dq, 2)
    assert len(result.steps) == 2 and len(decisions) > max(DECISIONS)
    return ctrl, decisions


def _gauss_newton(ctrl, problem, P0):
    """The controller's Gauss-Newton with its settings and a QP of its size, from P0."""
    sv = ctrl.settings.solver
    own, own_soft = ctrl.model.qps(ctrl.model.step_time)
    qp = LeastSquaresQP(own.n, own.n_in, eps_abs=sv.qp_eps_abs)
    soft = None
    if own_soft is not None:
        soft = LeastSquaresQP(own.n, own.n_in, eps_abs=sv.qp_eps_abs, soft=own_soft.soft)
    limit = sv.max_iterations(problem.first)
    result = gauss_newton(
        problem, qp, P0, problem.predict(P0), problem.horizon.steps, limit, sv.tolerance, soft
    )
    converged = not result.failed and result.iterations < limit
    return result, converged


@pytest.mark.parametrize("index", DECISIONS)
def test_slsqp_and_gauss_newton_reach_the_same_plan(captured, index):
    """The same decision problem, from the same start, solved two ways: SLSQP on the nonlinear prediction
    (its objective the merit, its constraints the terms' nonlinear rows) against the controller's
    Gauss-Newton, a ProxSuite QP of the linearized rows per iteration with a line search. Both converge to a
    physical plan with the same predicted torso error, to 3e-3 relative, and the SLSQP plan's merit is at
    most 1e-4 above the Gauss-Newton plan's (measured on all 21 decisions of this walk: errors within
    1.2e-3, merits from 3.1e-4 below to 3.3e-5 above; Gauss-Newton stops when an iteration improves the merit
    by less than 1e-3 of it)."""
    ctrl, decisions = captured
    problem, P0 = decisions[index]
    gn, gn_converged = _gauss_newton(ctrl, problem, P0)
    nl = solve_nonlinear(problem, P0)
    assert gn_converged and nl.converged, (gn.status, nl.status)
    assert problem.feasible(gn.prediction) and nl.feasible
    e_gn = problem.error(gn.prediction)
    assert nl.error == pytest.approx(e_gn, rel=3e-3)
    assert nl.merit <= merit_of(problem, gn.prediction, gn.P) * (1 + 1e-4)
    assert nl.merit < merit_of(problem, problem.predict(P0), P0)
    assert nl.iterations >= 1 and nl.evaluations > nl.iterations and nl.rounds >= 1


@pytest.mark.parametrize("index", DECISIONS)
def test_the_merit_and_its_gradient_come_from_the_least_squares_rows(captured, index):
    """The merit's summands are ``w (A P - b)^2`` of the least-squares rows at P (plus ``R P^2``), and the
    gradient ``2 A^T W (A P - b) + 2 R P`` equals central differences of the merit (step 1e-6, the torque
    Jacobian held at P's), at the decision's start and beside it."""
    _, decisions = captured
    problem, P0 = decisions[index]
    for P in (P0, P0 + 0.01 * problem.box.bound):
        plan = problem.predict(P)
        A, b, w = problem.least_squares(plan, P)
        summed = float(np.sum(w * (A @ P - b) ** 2) + np.sum(problem.regularization * P**2))
        assert merit_of(problem, plan, P) == pytest.approx(summed, rel=1e-12)
        du = plan.sample_du
        grad = merit_gradient(problem, plan, P)
        fd = np.zeros_like(P)
        for j in range(P.size):
            step = np.zeros_like(P)
            step[j] = 1e-6
            up, down = P + step, P - step
            fd[j] = (
                merit_of(problem, problem.predict(up), up, du)
                - merit_of(problem, problem.predict(down), down, du)
            ) / 2e-6
        np.testing.assert_allclose(grad, fd, rtol=0, atol=1e-5 * np.max(np.abs(grad)))


def test_a_plan_that_falls_gets_finite_values_and_a_start_that_falls_is_returned(captured):
    """SLSQP needs finite values: where P falls, the objective is large, the gradient zero and every
    constraint row fails; a start that falls is returned unchanged with its status."""
    _, decisions = captured
    problem, P0 = decisions[0]
    falls = -problem.box.bound
    assert problem.predict(falls).fell and not problem.predict(P0).fell
    nlp = NonlinearProgram(problem, P0)
    assert np.isfinite(nlp.objective(falls)) and nlp.objective(falls) >= FALLEN_MERIT
    assert nlp.objective(falls) > 1e3 * nlp.objective(P0)
    assert np.array_equal(nlp.gradient(falls), np.zeros(P0.size))
    c = nlp.constraints(falls)
    assert c.shape == (nlp.rows,) and np.all(np.isfinite(c)) and np.all(c < 0)
    assert np.all(nlp.constraint_jacobian(falls) == 0.0) and not nlp.holds(falls)
    assert nlp.holds(P0) == problem.feasible(problem.predict(P0))

    result = solve_nonlinear(problem, falls)
    assert result.status == START_FALLS and np.array_equal(result.P, falls)
    assert result.prediction.fell and not result.feasible and not result.reached and not result.converged
    assert result.error == np.inf and result.merit == np.inf and result.iterations == 0
    pushed = dataclasses.replace(problem, torso=problem.torso + np.array([0.0, 3.0]))
    assert solve_nonlinear(pushed, P0).status == START_FALLS
    with pytest.raises(ControllerError, match="the start falls"):
        NonlinearProgram(pushed, P0)


def test_the_solve_stops_at_the_stop_error(captured):
    _, decisions = captured
    problem, P0 = decisions[0]
    e0 = problem.error(problem.predict(P0))
    result = solve_nonlinear(problem, P0, stop_error=0.1 * e0)
    assert result.status == STOPPED and result.reached and not result.converged
    assert result.error <= 0.1 * e0
    at_start = solve_nonlinear(problem, P0, stop_error=e0)
    assert at_start.reached and at_start.iterations == 0 and np.array_equal(at_start.P, P0)


@pytest.mark.parametrize("limit", [1, 3])
def test_an_iteration_limit_keeps_the_best_iterate_whose_rows_hold(captured, limit):
    """Stopped by its iteration limit, the solve returns no plan worse in merit than its physical start."""
    _, decisions = captured
    problem, P0 = decisions[0]
    start = problem.predict(P0)
    assert problem.feasible(start)
    result = solve_nonlinear(problem, P0, max_iterations=limit)
    assert not result.converged and not result.reached and result.iterations == limit
    assert "Iteration limit" in result.status
    assert result.feasible and result.merit <= merit_of(problem, start, P0)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"problem": "rhc"}, "problem must be a DecisionProblem, got str"),
        ({"P0": np.zeros(3)}, r"P0 must have shape \({n},\)"),
        ({"P0": "zero"}, "P0 must be {n} numbers"),
        ({"P0": np.full(3, np.nan)}, "P0 must have shape"),
        ({"stop_error": -1e-3}, "stop_error must be a finite torso error >= 0 or None"),
        ({"stop_error": np.inf}, "stop_error must be"),
        ({"stop_error": "1e-3"}, "stop_error must be"),
        ({"stop_error": True}, "stop_error must be"),
        ({"gradient": 1}, "gradient must be True or False"),
        ({"max_iterations": 0}, "max_iterations must be an integer >= 1"),
        ({"max_iterations": 2.5}, "max_iterations must be an integer >= 1"),
        ({"max_iterations": True}, "max_iterations must be"),
    ],
)
def test_bad_arguments_are_named(captured, kwargs, message):
    _, decisions = captured
    problem, P0 = decisions[0]
    args = {"problem": problem, "P0": P0} | kwargs
    problem_arg, start = args.pop("problem"), args.pop("P0")
    with pytest.raises(ControllerError, match=message.format(n=P0.size)):
        solve_nonlinear(problem_arg, start, **args)
    with pytest.raises(ControllerError, match="P0 must be finite"):
        solve_nonlinear(problem, np.full(P0.size, np.nan))
