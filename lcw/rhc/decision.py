"""One decision of the RHC: a function of the model, a state and a measurement, returning the new state and
its record.

At a decision at time t, with the remaining time ``eta = t_k + t_f - t`` (eq. 13), :func:`decide`:

1. updates the belief about the model by the estimators (:mod:`lcw.rhc.estimation`) and, at the first
   decision of a step, the orbit aimed at (:class:`lcw.rhc.BeliefOrbit`);
2. builds the decision problem (:class:`lcw.rhc.DecisionProblem`): the family of eq. (14) from the planning
   state's S2 and the present reference acceleration (the one applied just before, so that the commanded
   acceleration, hence the torque, is continuous; at i = 0 the acceleration is free), the torso state, the
   belief and the terms of the settings;
3. solves it: from the plan in force expressed in the new family (:mod:`lcw.rhc.guesses`), Gauss-Newton on
   eq. (20) with one ProxSuite QP per iteration (:mod:`lcw.rhc.solver`)::

       min  sum_m w_m ||psi+_m - S1^f||_Q^2  +  objective terms  +  ||P||_R^2
       s.t. trust region and bounds on P; the constraint terms' rows at the n_s samples of the planned
            step(s), linearized: |u| <= u_max - margin, F_n >= F_min, |F_t| <= (mu - margin) F_n,
            no early impact, dq1 + dq2 >= rate at impact

4. keeps the plan: the last iterate if its nonlinear prediction is physical, else the most accurate physical
   iterate, else the previous plan (each counted as a failure in :class:`lcw.rhc.DecisionRecord`).

The decision is described by a :class:`lcw.rhc.supervisors.Request` (its time, the state it plans from,
whether it is the first of a step, how Gauss-Newton starts and stops) and returns an
:class:`lcw.rhc.supervisors.Outcome` (the state before and after, and the record).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence

import numpy as np

from lcw.planning.horizon import HorizonPrediction
from lcw.rhc.guesses import warm_start
from lcw.rhc.model import RHCModel
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.records import DecisionRecord, Plan
from lcw.rhc.solver import Candidate, Iterates, choose_plan, gauss_newton
from lcw.rhc.state import RHCState
from lcw.rhc.supervisors.base import Outcome, Request

Hook = Callable[[DecisionProblem, np.ndarray], None]
"""Called with the decision problem and the start P at the start of each decision's Gauss-Newton."""


def decide(model: RHCModel, state: RHCState, request: Request, hooks: Sequence[Hook] = ()) -> Outcome:
    """The decision of ``request`` from ``state`` on ``model`` (module doc). ``hooks`` are called with the
    problem and the start P before Gauss-Newton."""
    wall0 = time.perf_counter()
    t, q, dq, first = request.t, request.q, request.dq, request.first
    t_f = model.step_time if state.step_time is None else state.step_time
    eta = state.t_k + t_f - t
    if eta <= 1e-9:
        return Outcome(request, state, state, None)  # past the planned impact: the plan in force extrapolates
    plan, settings = state.plan, model.settings
    a0 = None if first or plan is None else plan.reference.evaluate(t)[2]
    base = model.base_reference(t, eta, q, dq, a0)
    previous = None if first or plan is None else (plan.P, plan.prediction)
    P = (
        warm_start(model.horizon, model.family, plan, base, first)
        if request.warm
        else np.zeros(model.horizon.dimension)
    )
    torso = np.array([q[2], dq[2]])
    belief = state.belief
    for estimator in settings.estimators:
        belief = estimator.update(
            belief,
            plan=plan,
            step=state.step,
            t=t,
            torso=torso,
            first=first,
            context=model.context,
            touchdown=request.touchdown,
        )
    orbit = model.follow(state.orbit, belief) if first else state.orbit
    anchor = P.copy() if state.transition and not first else None  # keep the transition the step planned
    problem = model.problem(base, torso, first, anchor, belief, orbit, state.transition)
    cur = problem.predict(P)
    err0, start_prediction = problem.error(cur), cur
    for hook in hooks:
        hook(problem, P)
    qp, soft_qp = model.qps(t_f)
    stop = settings.solver.tolerance if request.tolerance is None else request.tolerance
    limit = settings.solver.max_iterations(first)

    def solve(problem: DecisionProblem, start: Candidate, steps: int) -> Iterates:
        return gauss_newton(problem, qp, *start, steps, limit, stop, soft_qp)

    pushed = predicted_torso(state, t) if cur.fell and not first else None
    start = model.starting_point(orbit, state.transition)
    P, cur, iterations = start.start(problem, P, cur, q, dq, solve, pushed)
    result = solve(problem, (P, cur), problem.horizon.steps)
    (P, prediction), status, failed = choose_plan(problem, result, previous)
    new_plan = Plan(state.step, t, torso.copy(), P, prediction, belief, request.legs_offset)
    # the torso errors of the plan kept (a function of its prediction: those of the start when it is kept)
    error = err0 if prediction is start_prediction else problem.error(prediction)
    next_error = error if len(prediction.torso_plus) == 1 else problem.error(prediction, 0)
    record = DecisionRecord(
        step=state.step,
        index=state.i,
        t=t,
        eta=eta,
        iterations=iterations + result.iterations,
        failed=failed,
        status=status,
        predicted_error=error,
        initial_error=err0,
        next_impact_error=next_error,
        p=P.copy(),
        peak_torque=_peak(prediction),
        wall_time=time.perf_counter() - wall0,
        disturbance=problem.disturbance,
        torso_mass=belief.torso_mass,
        slope=belief.slope,
        target=orbit.target.copy(),
    )
    after = dataclasses.replace(
        state,
        plan=new_plan,
        law=model.tracking_law(prediction.references[0], belief),
        belief=belief,
        orbit=orbit,
        planned_error=record.predicted_error,
    )
    return Outcome(request, state, after, record)


def _peak(prediction: HorizonPrediction) -> float:
    """The largest |u| on the plan's samples (N m; NaN without samples)."""
    return float(np.max(np.abs(prediction.sample_u))) if prediction.sample_u.size else math.nan


def predicted_torso(state: RHCState, t: float) -> np.ndarray | None:
    """The torso state (q3, dq3) the plan in force predicted for t (None: none, or it fell)."""
    plan = state.plan
    if plan is None or plan.step != state.step:
        return None
    return plan.belief.predictor.torso_state_at(
        plan.reference, plan.torso, plan.t, t, plan.belief.disturbance
    )
