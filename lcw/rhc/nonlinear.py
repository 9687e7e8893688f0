"""Eq. (20) as a nonlinear program, solved by SciPy's SLSQP on the nonlinear prediction: a second solver of
the decision problem that the Gauss-Newton/ProxSuite path (:mod:`lcw.rhc.solver`) solves, built from the same
:class:`lcw.rhc.problem.DecisionProblem` and its terms (:mod:`lcw.rhc.terms`).

- The objective is the problem's merit on the nonlinear prediction of P, every objective term summed as
  :meth:`DecisionProblem.merit` sums them: the target, the error terms (the look-ahead), the effort terms (the
  torque change) and the regularization ``||P||_R^2``.
- Its gradient comes from the same terms' least-squares rows at P (:meth:`DecisionProblem.least_squares`:
  ``(A, b, w)``, the merit's summands being ``w (A P - b)^2``): ``2 A^T W (A P - b) + 2 R P``. The terms on
  the predicted torso are exact there (A is the prediction's sensitivity). The torque change measures
  ``du/dP (P - P_a)`` with a torque Jacobian du: the gradient is exact with du held fixed, and Gauss-Newton
  holds it at each iterate's. So SLSQP runs in *rounds*: each minimizes the merit with du frozen at the
  round's start (an objective whose gradient is exact), and the next round starts from its solution with
  the Jacobian there, until a round no longer moves P (:data:`MOVED`, :data:`ROUNDS` at most; each round
  moves P about a tenth of the one before). The solution is then a
  minimum of the merit with the torque Jacobian of its own prediction, as Gauss-Newton's fixed point is.
  (Following the merit with du(P) and the fixed-du gradient instead, SLSQP climbed: mid-step, the Jacobian's
  own change is up to a fifth of the merit's gradient.)
- The bounds are the box's bounds of P (:attr:`lcw.rhc.terms.ParameterBox.bound`), not its trust region.
- The constraints are the constraint terms' rows on the nonlinear prediction (``term.rows(plan, P,
  problem)``: each value within [lower, upper], Jacobian D), with the planning margins the QP plans with.
  As :meth:`DecisionProblem.constraint_rows` does for the QP, a row that a physical start violates is relaxed
  to "no worse than at the start" (in the recommended RHC the rows of the swing foot's final approach keep it
  0.01 rad above the ground, which the last sample before the impact never is), and a row that no plan
  changes at P (a zero Jacobian) is left to the nonlinear check. From an unphysical start every row keeps
  its bound: SLSQP's line search weighs the violation, as the QP's soft rows do
  (:attr:`lcw.rhc.PlanConstraints.violated`).

SLSQP's one tolerance (:data:`TOLERANCE`) bounds both the change of the merit at convergence (1e-16: the
square of the Gauss-Newton stop of 1e-8 on the torso error) and the rows' violation. The rows mix N m, N and
rad; each is scaled to a Jacobian of norm :data:`ROW_SCALE` at the start, so that an active row's round-off
(1e-15 at unit scale) stays below that tolerance (at unit scale SLSQP ran to its iteration limit on
decisions whose optimum has an active row). If SLSQP does not converge, the iterate of least merit whose rows
hold is kept.

A plan that falls has no prediction to judge, and SLSQP needs finite values: it gets a large merit
(:data:`FALLEN_MERIT` times the start's, at least :data:`FALLEN_MERIT`), a zero gradient and every constraint
row failing, so that SLSQP's line search steps back from it. A start that falls gives SLSQP nothing to
follow: it is returned as it is, with the status :data:`START_FALLS`.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from lcw.errors import ControllerError
from lcw.planning.horizon import HorizonPrediction
from lcw.rhc.problem import DecisionProblem

if TYPE_CHECKING:
    from scipy.optimize import OptimizeResult

FALLEN_MERIT = 1e6
"""The merit of a plan that falls, relative to the start's merit (and its least value)."""

TOLERANCE = 1e-16
"""SLSQP's ``ftol``: the change of the merit and the constraint rows' violation it converges to."""

ROW_SCALE = 1e-2
"""The norm of each constraint row's Jacobian at the start, as SLSQP sees the rows (module doc)."""

HOLDS = 1e-9
"""A constraint row holds if its violation is at most this (N m, N or rad, per unit Jacobian)."""

ROUNDS = 12
"""The most rounds of SLSQP, each with the torque Jacobian of its start (module doc)."""

MOVED = 1e-9
"""A round that moves no entry of P by more than this (rad, rad/s), or lowers its objective by at most
:data:`TOLERANCE`, ends the rounds."""

START_FALLS = "the start falls: no gradient to follow"
"""The status of a solve from a plan that falls."""

STOPPED = "stopped at stop_error"
"""The status of a solve stopped by its ``stop_error``."""

BEST_KEPT = " (best iterate kept)"
"""Added to SLSQP's message when it did not converge and an earlier iterate was better."""

Bounds = list[tuple[np.ndarray, np.ndarray]]
"""The (lower, upper) of each block of constraint rows, in the order of the terms' rows."""


@dataclass(frozen=True)
class NonlinearResult:
    """The outcome of :func:`solve_nonlinear`.

    Attributes:
        P: the decision vector the solve ended at (rad, rad/s).
        prediction: its nonlinear prediction over the horizon.
        error: its torso error after the horizon's last impact (:meth:`DecisionProblem.error`; inf if it
            falls).
        merit: its merit (:func:`merit_of`; inf if it falls).
        feasible: its prediction stands and is physical (:meth:`DecisionProblem.feasible`).
        iterations: SLSQP's major iterations, over all rounds.
        rounds: the rounds of SLSQP (module doc).
        evaluations: predictions made, each with its sensitivities (the start's included).
        wall_time: wall time of the solve (s).
        reached: with a ``stop_error``, the error reached it; without, SLSQP converged.
        converged: SLSQP reported convergence in the last round, and that round did not move P
            (:data:`MOVED`; a solve ended by ``stop_error`` has not converged).
        status: SLSQP's message of the last round, :data:`STOPPED` or :data:`START_FALLS`.
    """

    P: np.ndarray
    prediction: HorizonPrediction
    error: float
    merit: float
    feasible: bool
    iterations: int
    rounds: int
    evaluations: int
    wall_time: float
    reached: bool
    converged: bool
    status: str


def merit_of(
    problem: DecisionProblem, plan: HorizonPrediction, P: np.ndarray, du: np.ndarray | None = None
) -> float:
    """The merit of P on its nonlinear prediction ``plan`` (:meth:`DecisionProblem.merit`), the effort terms
    with the torque Jacobian ``du`` (default: the plan's own, ``plan.sample_du``); inf if it falls."""
    return problem.merit(plan, P, plan.sample_du if du is None else du)


def merit_gradient(
    problem: DecisionProblem, plan: HorizonPrediction, P: np.ndarray, du: np.ndarray | None = None
) -> np.ndarray:
    """The gradient in P of :func:`merit_of` with the torque Jacobian ``du`` held fixed (default: the plan's
    own), from the least-squares rows at P: ``2 A^T W (A P - b) + 2 R P``. ``plan`` must stand."""
    if du is not None:
        plan = dataclasses.replace(plan, sample_du=du)
    A, b, w = problem.least_squares(plan, P)
    return 2.0 * A.T @ (w * (A @ P - b)) + 2.0 * problem.regularization * P


def relaxed_bounds(
    problem: DecisionProblem, plan: HorizonPrediction, P: np.ndarray, relax: bool = True
) -> Bounds:
    """The bounds of the constraint terms' rows at P (``plan``: its prediction); with ``relax``, a row it
    violates is relaxed to "no worse than at P", as :meth:`DecisionProblem.constraint_rows` relaxes it."""
    out = []
    for term in problem.constraints:
        for _D, v, lower, upper in term.rows(plan, P, problem):
            v = np.atleast_1d(np.asarray(v, dtype=float))
            lo = np.broadcast_to(np.asarray(lower, dtype=float), v.shape)
            up = np.broadcast_to(np.asarray(upper, dtype=float), v.shape)
            out.append((np.minimum(lo, v), np.maximum(up, v)) if relax else (lo, up))
    return out


def constraint_rows(
    problem: DecisionProblem, plan: HorizonPrediction, P: np.ndarray, bounds: Bounds
) -> tuple[np.ndarray, np.ndarray]:
    """The constraint terms' rows at P as ``c(P) >= 0`` within ``bounds`` (:func:`relaxed_bounds`): the values
    ``value - lower`` and ``upper - value`` for every finite bound, in the order of the terms, and their
    Jacobian; a row with a zero Jacobian at P is 1 (left to the nonlinear check) with a zero Jacobian."""
    blocks = [row for term in problem.constraints for row in term.rows(plan, P, problem)]
    if len(blocks) != len(bounds):
        raise ControllerError(f"{len(bounds)} blocks of bounds for {len(blocks)} blocks of constraint rows")
    values, jacobians = [], []
    for (D, v, _lower, _upper), (lo, up) in zip(blocks, bounds, strict=True):
        D = np.atleast_2d(np.asarray(D, dtype=float))
        v = np.atleast_1d(np.asarray(v, dtype=float))
        if v.shape != lo.shape:
            raise ControllerError(
                f"a block of constraint rows changed from {lo.shape[0]} to {v.shape[0]} rows"
            )
        fixed = ~np.any(D != 0.0, axis=1)
        for bound, sign in ((lo, 1.0), (up, -1.0)):
            side = np.isfinite(bound)
            if np.any(side):
                values.append(np.where(fixed[side], 1.0, sign * (v[side] - bound[side])))
                jacobians.append(np.where(fixed[side, None], 0.0, sign * D[side]))
    if not values:
        return np.zeros(0), np.zeros((0, P.shape[0]))
    return np.concatenate(values), np.vstack(jacobians)


class NonlinearProgram:
    """SLSQP's functions of eq. (20) for one problem from a standing start (module doc): the objective, its
    gradient, the constraint rows ``c(P) >= 0`` and their Jacobian, each finite also where P falls.

    Args:
        problem: the decision problem.
        P0: the start (the horizon's P), within the bounds; its prediction must stand.
        start: the prediction of P0, if made already.

    Attributes:
        du: the torque Jacobian the effort terms use (the start's; :func:`solve_nonlinear` moves it between
            its rounds).
        fallen: the objective of a plan that falls (:data:`FALLEN_MERIT` times the start's merit, or more).
        bounds: the constraint rows' bounds (:func:`relaxed_bounds` at the start).
        scale: the scale of each constraint row (:data:`ROW_SCALE` over its Jacobian's norm at the start).
        rows: the number of constraint rows.
        evaluations: predictions made so far (the last few are kept for the functions at the same P).
    """

    def __init__(
        self, problem: DecisionProblem, P0: np.ndarray, start: HorizonPrediction | None = None
    ) -> None:
        self.problem = problem
        self.evaluations = 0
        self._cache: dict[bytes, HorizonPrediction] = {}
        if start is not None:
            self._cache[np.asarray(P0, dtype=float).tobytes()] = start
            self.evaluations = 1
        start = self.prediction(P0)
        if start.fell:
            raise ControllerError("NonlinearProgram: the start falls (no prediction to start from)")
        self.du = start.sample_du
        self.fallen = FALLEN_MERIT * max(1.0, merit_of(problem, start, P0))
        self.bounds = relaxed_bounds(problem, start, P0, relax=problem.feasible(start))
        c0, D0 = constraint_rows(problem, start, P0, self.bounds)
        norms = np.linalg.norm(D0, axis=1)
        self.scale = ROW_SCALE / np.where(norms > 0.0, norms, 1.0)
        self.rows = c0.shape[0]
        self.n = P0.shape[0]

    def prediction(self, P: np.ndarray) -> HorizonPrediction:
        """The prediction of P (kept for the next calls at the same P)."""
        key = np.asarray(P, dtype=float).tobytes()
        if key not in self._cache:
            if len(self._cache) >= 4:
                self._cache.clear()
            self._cache[key] = self.problem.predict(np.asarray(P, dtype=float))
            self.evaluations += 1
        return self._cache[key]

    def objective(self, P: np.ndarray) -> float:
        """The merit of P with the torque Jacobian :attr:`du` (:func:`merit_of`), or :attr:`fallen` if it
        falls."""
        plan = self.prediction(P)
        return self.fallen if plan.fell else merit_of(self.problem, plan, P, self.du)

    def gradient(self, P: np.ndarray) -> np.ndarray:
        """The gradient of :meth:`objective` (:func:`merit_gradient`; zero if P falls)."""
        plan = self.prediction(P)
        return np.zeros(self.n) if plan.fell else merit_gradient(self.problem, plan, P, self.du)

    def constraints(self, P: np.ndarray) -> np.ndarray:
        """The scaled rows ``c(P) >= 0`` (:func:`constraint_rows`), all -:data:`ROW_SCALE` if P falls."""
        plan = self.prediction(P)
        if plan.fell:
            return np.full(self.rows, -ROW_SCALE)
        return self.scale * constraint_rows(self.problem, plan, P, self.bounds)[0]

    def constraint_jacobian(self, P: np.ndarray) -> np.ndarray:
        """The Jacobian of :meth:`constraints` (zero if P falls)."""
        plan = self.prediction(P)
        if plan.fell:
            return np.zeros((self.rows, self.n))
        return self.scale[:, None] * constraint_rows(self.problem, plan, P, self.bounds)[1]

    def holds(self, P: np.ndarray) -> bool:
        """P stands and its constraint rows hold (to :data:`HOLDS`)."""
        return not self.prediction(P).fell and bool(np.all(self.constraints(P) >= -HOLDS * self.scale))


def _checked_start(
    problem: object, P0: object, stop_error: object, gradient: object, max_iterations: object
) -> np.ndarray:
    """P0 as an array, after the checks of the arguments of :func:`solve_nonlinear`."""
    where = "solve_nonlinear"
    if not isinstance(problem, DecisionProblem):
        raise ControllerError(f"{where}: problem must be a DecisionProblem, got {type(problem).__name__}")
    n = problem.horizon.dimension
    try:
        P = np.array(P0, dtype=float)
    except (TypeError, ValueError):
        raise ControllerError(f"{where}: P0 must be {n} numbers (the horizon's P), got {P0!r}") from None
    if P.shape != (n,):
        raise ControllerError(f"{where}: P0 must have shape ({n},) (the horizon's P), got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ControllerError(f"{where}: P0 must be finite, got {P}")
    if stop_error is not None and not (
        isinstance(stop_error, numbers.Real)
        and not isinstance(stop_error, bool)
        and float(stop_error) >= 0
        and math.isfinite(stop_error)
    ):
        raise ControllerError(
            f"{where}: stop_error must be a finite torso error >= 0 or None, got {stop_error!r}"
        )
    if not isinstance(gradient, bool):
        raise ControllerError(f"{where}: gradient must be True or False, got {gradient!r}")
    if (
        isinstance(max_iterations, bool)
        or not isinstance(max_iterations, numbers.Integral)
        or max_iterations < 1
    ):
        raise ControllerError(f"{where}: max_iterations must be an integer >= 1, got {max_iterations!r}")
    return P


def solve_nonlinear(
    problem: DecisionProblem,
    P0: np.ndarray,
    *,
    stop_error: float | None = None,
    gradient: bool = True,
    max_iterations: int = 200,
) -> NonlinearResult:
    """Solve eq. (20) of ``problem`` with SLSQP from P0 (module doc).

    Args:
        problem: the decision problem.
        P0: the start (the horizon's P, rad and rad/s); a start outside the bounds is moved onto them.
        stop_error: stop as soon as an iterate's torso error (:meth:`DecisionProblem.error`) is at most this
            (None: run SLSQP to its own convergence).
        gradient: the gradients of the objective and of the constraints from the prediction's sensitivities
            (module doc); False: SciPy's finite differences.
        max_iterations: SLSQP's iteration limit over all rounds, >= 1.
    """
    from scipy.optimize import minimize

    P0 = _checked_start(problem, P0, stop_error, gradient, max_iterations)
    bound = problem.box.bound
    P0 = np.clip(P0, -bound, bound)
    t0 = time.perf_counter()
    start = problem.predict(P0)
    if start.fell:
        return _result(problem, P0, start, (0, 0, 1), t0, False, False, START_FALLS)
    if stop_error is not None and problem.error(start) <= stop_error:
        return _result(problem, P0, start, (0, 0, 1), t0, True, False, STOPPED)
    nlp = NonlinearProgram(problem, P0, start)
    stopped: list[np.ndarray] = []
    iterates = [P0]

    def callback(intermediate_result: OptimizeResult) -> None:
        P = np.array(intermediate_result.x, dtype=float)
        iterates.append(P)
        if stop_error is not None and problem.error(nlp.prediction(P)) <= stop_error:
            stopped.append(P)
            raise StopIteration

    constraints = []
    if nlp.rows:
        constraint = {"type": "ineq", "fun": nlp.constraints}
        if gradient:
            constraint["jac"] = nlp.constraint_jacobian
        constraints.append(constraint)
    P, iterations, rounds, converged, still = P0, 0, 0, False, False
    while rounds < ROUNDS and iterations < max_iterations and not stopped:
        rounds += 1
        before = nlp.objective(P)
        r = minimize(
            nlp.objective,
            P,
            jac=nlp.gradient if gradient else None,
            method="SLSQP",
            bounds=list(zip(-bound, bound, strict=True)),
            constraints=constraints,
            options={"ftol": TOLERANCE, "maxiter": int(max_iterations - iterations)},
            callback=callback,
        )
        iterations += int(r.nit)
        x = np.array(r.x, dtype=float)
        still = float(np.max(np.abs(x - P))) <= MOVED or before - nlp.objective(x) <= TOLERANCE
        P, status, converged = x, str(r.message), bool(r.success)
        plan = nlp.prediction(P)
        if not converged or plan.fell or still:
            break
        nlp.du = plan.sample_du  # the next round with the torque Jacobian of this round's solution
    converged = converged and still
    if stopped:
        P, status, converged = stopped[0], STOPPED, False
    elif not converged:
        own = lambda x: merit_of(problem, nlp.prediction(x), x)  # noqa: E731
        best = min((x for x in [*iterates, P] if nlp.holds(x)), key=own, default=P)
        if own(best) < own(P):
            P, status = best, status + BEST_KEPT
    plan = nlp.prediction(P)
    reached = problem.error(plan) <= stop_error if stop_error is not None else converged
    return _result(problem, P, plan, (iterations, rounds, nlp.evaluations), t0, reached, converged, status)


def _result(
    problem: DecisionProblem,
    P: np.ndarray,
    plan: HorizonPrediction,
    counts: tuple[int, int, int],
    t0: float,
    reached: bool,
    converged: bool,
    status: str,
) -> NonlinearResult:
    iterations, rounds, evaluations = counts
    return NonlinearResult(
        P=P,
        prediction=plan,
        error=problem.error(plan),
        merit=merit_of(problem, plan, P),
        feasible=problem.feasible(plan),
        iterations=iterations,
        rounds=rounds,
        evaluations=evaluations,
        wall_time=time.perf_counter() - t0,
        reached=bool(reached),
        converged=converged,
        status=status,
    )
