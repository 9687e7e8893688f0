"""The decision problem of one decision instant (eq. 20): what a plan is predicted to do, and how it is
judged.

A :class:`DecisionProblem` holds the present step's p = 0 reference, the torso state it plans from, the
disturbance it plans with, the horizon's prediction, and its terms (:mod:`lcw.rhc.terms`,
:mod:`lcw.rhc.constraints`). It predicts for any decision vector P, assembles the QP of one Gauss-Newton step
around a plan (:meth:`least_squares`, :meth:`constraint_rows`), and evaluates plans on their nonlinear
prediction (:meth:`error`, :meth:`merit`, :meth:`violation`). It has no state of its own: the same problem
under a fraction of the disturbance (:meth:`with_disturbance`) is a new object.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from lcw.model.parameters import PhysicalLimits, WalkerParameters
from lcw.planning.horizon import HorizonPrediction, HorizonPredictor
from lcw.planning.reference import Reference
from lcw.rhc.constraints import ConstraintTerm, ParameterBox, drop_implied_rows
from lcw.rhc.terms import ObjectiveTerm, Target


@dataclass(frozen=True)
class DecisionProblem:
    """Eq. (20) at one decision instant (module doc).

    Attributes:
        base: the present step's p = 0 member of the reference family (its t0 is the decision instant).
        torso: S1 = (q3, dq3) planned from (rad, rad/s).
        first: the first decision of a step (the present acceleration then depends on p).
        disturbance: delta, the torque on the unactuated row the predictions use (N m).
        horizon: the prediction over the horizon (with the believed model's one-step predictor).
        target: the torso target S1^f (an error term, and the measure of a plan's error).
        error_terms: further terms on the predicted torso (the look-ahead), after the target.
        effort_terms: terms on P (the torque change).
        regularization: the diagonal of R (the QP's ``||P||_R^2``).
        box: trust region and bounds of P.
        constraints: the constraint terms (empty: no rows, every standing plan is physical).
        limits: the physical limits the plan must respect; params: the walker's parameters.
        slope_forces: the disturbance is read as a ground slope in the contact rows
            (:attr:`lcw.rhc.DisturbanceObserver.slope_forces`).
    """

    base: Reference
    torso: np.ndarray
    first: bool
    disturbance: float
    horizon: HorizonPredictor
    target: Target
    error_terms: tuple[ObjectiveTerm, ...]
    effort_terms: tuple[ObjectiveTerm, ...]
    regularization: np.ndarray
    box: ParameterBox
    constraints: tuple[ConstraintTerm, ...]
    limits: PhysicalLimits
    params: WalkerParameters
    slope_forces: bool = False

    def with_disturbance(self, delta: float) -> DecisionProblem:
        """The same problem planning with the disturbance ``delta`` (N m)."""
        return dataclasses.replace(self, disturbance=float(delta))

    # ------------------------------------------------------------------ predictions
    def predict(self, P: np.ndarray, steps: int | None = None) -> HorizonPrediction:
        """The prediction of the plan P over the horizon (``steps`` = 1: the present step only)."""
        return self.horizon.predict(
            self.base, P, self.torso, self.first, steps=steps, disturbance=self.disturbance
        )

    # ------------------------------------------------------------------ judging plans
    def error(self, plan: HorizonPrediction, which: int = -1) -> float:
        """The torso error of a plan after impact ``which`` of the horizon (RMS of the weighted errors)."""
        return self.target.error(plan, which)

    def merit(
        self, plan: HorizonPrediction, P: np.ndarray | None = None, du: np.ndarray | None = None
    ) -> float:
        """The QP objective with the nonlinear torso errors: with P (and the torque Jacobian du of the
        linearization) also the regularization and the effort terms (module doc of :mod:`lcw.rhc.terms`)."""
        if plan.fell:
            return math.inf
        total = 0.0
        if P is not None:
            total += float(np.sum(self.regularization * P**2))
            for term in self.effort_terms:
                for part in term.merit(plan, P, du):
                    total += part
        for term in (self.target, *self.error_terms):
            for part in term.merit(plan, P, du):
                total += part
        return total

    def violation(self, plan: HorizonPrediction) -> float:
        """How far the nonlinear prediction is from physical (0: physical; inf: it falls): the largest of
        the constraint terms' violations (relative torque excess, pulling normal force and friction excess
        relative to the weight, 1 for an early impact, a swing foot not coming down, an impact that pulls or
        slips, or a trailing foot that does not lift off)."""
        if plan.fell:
            return math.inf
        parts = [v for term in self.constraints for v in term.violation(plan, self)]
        worst = max(parts) if parts else 0.0
        return worst if worst > 0.0 else 0.0

    def feasible(self, plan: HorizonPrediction) -> bool:
        """The nonlinear prediction stands and is physical."""
        return not plan.fell and self.violation(plan) == 0.0

    # ------------------------------------------------------------------ the QP of one Gauss-Newton step
    def least_squares(
        self, plan: HorizonPrediction, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked weighted least squares (A, b, weights) of one Gauss-Newton step around P: the error terms,
        then the effort terms."""
        rows = [
            r for term in (self.target, *self.error_terms, *self.effort_terms) if (r := term.rows(plan, P))
        ]
        A, b, w = zip(*rows, strict=True)
        return np.vstack(A), np.concatenate(b), np.concatenate(w)

    def constraint_rows(
        self,
        plan: HorizonPrediction,
        P: np.ndarray,
        n_rows: int,
        freeze_end: bool = False,
        screen: bool = True,
        keep_violated: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Rows l <= C P <= u (``n_rows`` of them, padded with empty rows): the box on P, then every
        constraint term's rows linearized at P; and the mask of the sample rows P violates (of those that
        depend on P: a row no plan can change is left to the nonlinear check).

        A sample row already violated at P is relaxed to "no worse than now", so P itself is feasible and
        the QP always is; the nonlinear check then decides whether the plan is physical. With
        ``keep_violated`` such a row keeps its bound (for a QP that softens the masked rows,
        :attr:`lcw.rhc.GaussNewtonSettings.soft_rows`). ``freeze_end`` keeps the end parameters where they are
        (used while planning one step ahead only). ``screen`` replaces the rows that no P in the box can
        violate by empty rows (:func:`lcw.rhc.constraints.drop_implied_rows`; a violated row is never one).
        """
        n = P.shape[0]
        lo_p, up_p = self.box.limits(P, freeze_end)
        rows, lo, up, violated = [np.eye(n)], [lo_p], [up_p], [np.zeros(n, bool)]
        if self.constraints:
            for term in self.constraints:
                for D, v0, lo_v, up_v in term.rows(plan, P, self):
                    c0 = v0 - D @ P
                    rows.append(D)
                    violated.append(((v0 < lo_v) | (v0 > up_v)) & np.any(D != 0.0, axis=1))
                    if keep_violated:
                        lo.append(lo_v - c0)
                        up.append(up_v - c0)
                    else:
                        lo.append(np.minimum(lo_v, v0) - c0)
                        up.append(np.maximum(up_v, v0) - c0)
            pad = n_rows - sum(r.shape[0] for r in rows)
            if pad > 0:  # fewer samples than the QP was sized for (short horizons): unused rows
                rows.append(np.zeros((pad, n)))
                lo.append(-np.ones(pad))
                up.append(np.ones(pad))
                violated.append(np.zeros(pad, bool))
        C, lo_c, up_c, mask = (
            np.vstack(rows),
            np.concatenate(lo),
            np.concatenate(up),
            np.concatenate(violated),
        )
        if not screen:
            return C, lo_c, up_c, mask
        return (*drop_implied_rows(C, lo_c, up_c, lo_p, up_p, n), mask)
