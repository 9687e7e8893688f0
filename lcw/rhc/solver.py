"""The solver of the decision problem: Gauss-Newton on eq. (20), one ProxSuite QP per iteration
(:mod:`lcw.rhc.qp`), and the choice of the plan to keep.

Each iteration linearizes the prediction around the present plan (forward sensitivities,
:mod:`lcw.planning.prediction`), solves the QP of the problem's rows within the trust region, and takes the
step with a backtracking line search on the nonlinear merit, until the predicted torso error is below
``tolerance`` or Gauss-Newton stops improving. The last iterate is the new plan if its nonlinear prediction
is physical; otherwise the most accurate physical iterate, otherwise the previous plan is kept
(:func:`choose_plan`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.planning.horizon import HorizonPrediction
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.qp import LeastSquaresQP, SoftRows

Candidate = tuple[np.ndarray, HorizonPrediction]
"""A decision vector P and its prediction."""


@dataclass(frozen=True)
class GaussNewtonSettings:
    """Settings of the solver.

    Attributes:
        iterations: largest number of Gauss-Newton steps (QP solves) per decision, >= 1.
        first_iterations: the same for the first decision of a step (where the big corrections are made).
        tolerance: stop when the predicted torso error (RMS of the weighted q3, dq3 errors after the last
            impact of the horizon) is below this, > 0.
        regularization: weight of ||P||^2 on the bump entries (1/rad^2), >= 0: keeps the QP strictly convex.
        qp_eps_abs: ProxSuite absolute tolerance, > 0.
        soft_rows: how a sample row that the plan being improved already violates enters the QP of the next
            Gauss-Newton step. None: relaxed to "no worse than now" (the QP stays feasible at that plan, and
            cannot trade the violation away). A :class:`lcw.rhc.qp.SoftRows` penalty: if that plan is
            unphysical (its nonlinear prediction breaks a physical limit), the row keeps its bound, softened
            by the QP's slack with that penalty (exact: with a linear weight above the rows' multipliers the
            step is the hard one whenever the hard rows can be met), and the line search also takes a step
            that makes the prediction less unphysical. Steps from physical plans are the same either way.
    """

    iterations: int = 4
    first_iterations: int = 8
    tolerance: float = 1e-8
    regularization: float = 1e-10
    qp_eps_abs: float = 1e-9
    soft_rows: SoftRows | None = None

    def __post_init__(self) -> None:
        checks = {
            "iterations": isinstance(self.iterations, int) and self.iterations >= 1,
            "first_iterations": isinstance(self.first_iterations, int) and self.first_iterations >= 1,
            "tolerance": self.tolerance > 0 and math.isfinite(self.tolerance),
            "regularization": self.regularization >= 0 and math.isfinite(self.regularization),
            "qp_eps_abs": self.qp_eps_abs > 0 and math.isfinite(self.qp_eps_abs),
            "soft_rows": self.soft_rows is None or isinstance(self.soft_rows, SoftRows),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(f"GaussNewtonSettings.{name} out of range: {getattr(self, name)!r}")

    def max_iterations(self, first: bool) -> int:
        """The iteration limit of a decision."""
        return self.first_iterations if first else self.iterations


@dataclass(frozen=True)
class Iterates:
    """The outcome of :func:`gauss_newton`.

    Attributes:
        P, prediction: the last iterate.
        iterates: every iterate, the start first.
        iterations: QP solves.
        status: the last QP's status, "converged" (nothing to do) or "converged (line search)".
        failed: a QP failed.
    """

    P: np.ndarray
    prediction: HorizonPrediction
    iterates: list[Candidate]
    iterations: int
    status: str
    failed: bool


def gauss_newton(
    problem: DecisionProblem,
    qp: LeastSquaresQP,
    P: np.ndarray,
    cur: HorizonPrediction,
    steps: int,
    max_iterations: int,
    tolerance: float,
    soft_qp: LeastSquaresQP | None = None,
) -> Iterates:
    """Gauss-Newton from (P, cur) over ``steps`` steps of the horizon (fewer than the horizon's: the end
    parameters stay where they are), with a trust region and a backtracking line search on the merit.

    With ``soft_qp`` (a QP of the same size with soft rows, :attr:`GaussNewtonSettings.soft_rows`), a step
    from an unphysical plan (its nonlinear prediction breaks a physical limit,
    :meth:`DecisionProblem.violation`) keeps the bounds of the rows that plan violates as soft rows; the line
    search then also takes a step that lowers the nonlinear violation, and such a step does not end
    Gauss-Newton by itself. If that QP fails, the step is the hard one with the rows relaxed. A physical plan
    that only eats into the planning margins is stepped from with the relaxed rows, as without it."""
    iterates = [(P, cur)]
    iterations, status = 0, "converged"
    freeze_end = steps != problem.horizon.steps
    while iterations < max_iterations and not cur.fell and problem.error(cur) > tolerance:
        iterations += 1
        C, lo, up, violated = problem.constraint_rows(cur, P, qp.n_in, freeze_end=freeze_end)
        A, b, wts = problem.least_squares(cur, P)
        # soft rows only from a plan that breaks a physical limit, not only a planning margin
        v_cur = problem.violation(cur) if soft_qp is not None and np.any(violated) else 0.0
        softened = v_cur > 0.0
        res = None
        if softened and soft_qp is not None:
            kept = problem.constraint_rows(cur, P, qp.n_in, freeze_end=freeze_end, keep_violated=True)
            res = soft_qp.solve(A, b, wts, problem.regularization, *kept[:3], soft=violated)
            softened = res.ok  # otherwise the step of the relaxed rows ("no worse than now")
        if res is None or not softened:
            res = qp.solve(A, b, wts, problem.regularization, C, lo, up)
        status = res.status
        if not res.ok:
            return Iterates(P, cur, iterates, iterations, status, True)
        step = res.x - P
        accepted = None
        du = cur.sample_du
        m_cur = problem.merit(cur, P, du)
        for alpha in (1.0, 0.5, 0.25):
            trial = problem.predict(P + alpha * step, steps=steps)
            if trial.fell:
                continue
            # in order, each only if the one before fails: a better merit, a first physical plan, or (from an
            # unphysical plan with soft rows) a less unphysical one
            if (
                problem.merit(trial, P + alpha * step, du) < m_cur
                or (problem.feasible(trial) and not problem.feasible(cur))
                or (softened and problem.violation(trial) < v_cur)
            ):
                accepted = (P + alpha * step, trial)
                break
        if accepted is None:
            status = "converged (line search)"
            break
        moved = float(np.max(np.abs(accepted[0] - P)))
        e_old = problem.error(cur)
        m_new = problem.merit(accepted[1], accepted[0], du)
        P, cur = accepted
        iterates.append((P, cur))
        if moved < 1e-10 or (
            not softened and (abs(e_old - problem.error(cur)) < 1e-3 * e_old or m_cur - m_new < 1e-3 * m_cur)
        ):
            # converged: the step no longer moves P, the torso error, or the regularized objective
            # (near the regularized optimum the torque-change penalty, not the error, decides)
            break
    return Iterates(P, cur, iterates, iterations, status, False)


def choose_plan(
    problem: DecisionProblem, result: Iterates, previous: Candidate | None
) -> tuple[Candidate, str, bool]:
    """The plan to keep, its status and whether the decision failed: the last iterate if it is physical and
    no QP failed; otherwise the most accurate physical iterate, otherwise the previous plan if it is
    physical, otherwise the least violating candidate (the plan in force counts as one)."""
    P, cur, status, failed = result.P, result.prediction, result.status, result.failed
    if problem.feasible(cur) and not failed:
        return (P, cur), status, False
    feasible = [it for it in result.iterates if problem.feasible(it[1])]
    if feasible:
        return (
            min(feasible, key=lambda it: problem.error(it[1])),
            status + " (kept best physical iterate)",
            True,
        )
    if previous is not None and problem.feasible(previous[1]):
        return previous, status + " (kept previous plan)", True
    candidates = result.iterates + ([previous] if previous is not None else [])
    chosen = min(candidates, key=lambda it: (problem.violation(it[1]), problem.merit(it[1])))
    return chosen, status + " (no physical plan)", True
