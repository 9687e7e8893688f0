"""The objective terms of the decision problem (eq. 20), each adding its own rows to the QP of one
Gauss-Newton step.

The objective is the weighted least squares ``sum_m w_m ||psi+_m - S1^f||_Q^2`` (:class:`Target`, always
there), with the terms of :attr:`lcw.rhc.RHCSettings.objective`: the torque change a plan asks of the hips
(:class:`TorqueChange`) and a look-ahead on the torso error the next step would inherit
(:class:`LookAhead`); the regularization ``||P||_R^2`` is the QP's own.

An objective term is a frozen settings object (an :class:`Objective`) that builds, at each decision, the
term of that decision (an :class:`ObjectiveTerm`) from what the decision knows (:class:`TermContext`). The
term gives its linearized rows ``(A, b, weights)`` around the present P, and its share of the *merit*, the
same objective evaluated on the nonlinear prediction (the line search compares merits). Terms on the
predicted torso are *error* terms, terms on P *effort* terms:
``merit = ||P||_R^2 + effort terms + error terms``.

The constraint rows are in :mod:`lcw.rhc.constraints`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Literal, Protocol, runtime_checkable

import numpy as np

from lcw.errors import check_fields
from lcw.planning.horizon import HorizonPrediction
from lcw.rhc.linearization import OrbitLinearization
from lcw.rhc.target import AimedOrbit

Rows = tuple[np.ndarray, np.ndarray, np.ndarray]
"""Least-squares rows (A, b, weights): the term is ``sum_i weights_i (A_i P - b_i)^2``."""


@dataclass(frozen=True)
class TermContext:
    """What a decision tells its objective terms.

    Attributes:
        first: the first decision of a step.
        transition: the step aims at a new orbit (:meth:`lcw.rhc.RHCController.retarget`).
        anchor: the P a mid-step decision of a transition step measures the torque change from (the plan in
            force in the decision's family), None otherwise.
        u_max: the torque bound (N m).
        weights: the diagonal of Q (1/rad^2, s^2/rad^2).
        linearization: the designed orbit's linearization.
        orbit: the orbit aimed at.
    """

    first: bool
    transition: bool
    anchor: np.ndarray | None
    u_max: float
    weights: np.ndarray
    linearization: OrbitLinearization
    orbit: AimedOrbit


class ObjectiveTerm(Protocol):
    """A term of one decision's objective (module doc)."""

    def rows(self, plan: HorizonPrediction, P: np.ndarray) -> Rows | None:
        """Its least-squares rows linearized around P (None: none here)."""

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        """Its share of the merit, as the summands in the order they are added."""


@runtime_checkable
class Objective(Protocol):
    """Settings of an objective term (module doc): ``on`` is "torso" for an error term, "plan" for an
    effort term; ``name`` names it in overrides (``--set NAME.FIELD=VALUE``)."""

    name: ClassVar[str]
    on: ClassVar[Literal["torso", "plan"]]

    def term(self, context: TermContext) -> ObjectiveTerm | None:
        """The term of the decision described by ``context`` (None: none at this decision)."""


class Target:
    """The torso target of eq. (20): ``sum_m w_m ||psi+_m - S1^f||_Q^2`` over the impacts of the horizon, with
    w = 1 for the last one and ``intermediate_weight`` for the first of two."""

    def __init__(self, target: np.ndarray, weights: np.ndarray, intermediate_weight: float = 0.0) -> None:
        self.target = np.asarray(target, dtype=float)
        self.weights = np.asarray(weights, dtype=float)
        self.intermediate_weight = float(intermediate_weight)

    def error(self, plan: HorizonPrediction, which: int = -1) -> float:
        """RMS of the weighted (q3, dq3) errors after impact ``which`` of the horizon (inf if it falls)."""
        if plan.fell:
            return math.inf
        e = plan.torso_plus[which] - self.target
        return float(np.sqrt(np.sum(self.weights * e**2) / np.sum(self.weights)))

    def _weight(self, k: int, m: int) -> float:
        return 1.0 if k == m - 1 else self.intermediate_weight

    def rows(self, plan: HorizonPrediction, P: np.ndarray) -> Rows:
        """Its least-squares rows linearized around P."""
        m = plan.torso_plus.shape[0]
        rows, rhs, wts = [], [], []
        for k in range(m):
            J = plan.jacobians[k]
            r = plan.torso_plus[k] - self.target
            rows.append(J)
            rhs.append(J @ P - r)
            wts.append(self.weights * self._weight(k, m))
        return np.vstack(rows), np.concatenate(rhs), np.concatenate(wts)

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        """Its share of the merit."""
        m = plan.torso_plus.shape[0]
        parts = []
        for k in range(m):
            e = plan.torso_plus[k] - self.target
            parts.append(self._weight(k, m) * float(np.sum(self.weights * e**2)))
        return parts


@dataclass(frozen=True)
class TorqueChange:
    """The torque-change term: among plans that reach S1^f, prefer those that change the hip torques least
    (zero on the orbit, P = 0): ``rho / (n_s u_max^2) sum_j |du_j/dP (P - P_a)|^2`` over the n_s constraint
    samples, with the anchor P_a = 0 (the p = 0 member of the decision's family).

    A step that aims at a new orbit (:meth:`lcw.rhc.RHCController.retarget`, e.g. a speed command's change)
    has to change the torques: the p = 0 member from the old orbit's state does not land on the new one. On
    such a *transition* step the first decision weighs the torque change by ``transition_weight``, and the
    later decisions anchor the term at the plan in force (P_a: its P in the decision's family) instead of
    p = 0: they trade only the change of the transition the first decision planned against the target, not
    the transition itself, which is commanded and no error to filter.

    Attributes:
        weight: rho (dimensionless), >= 0 (0: no term).
        midstep_weight: rho of the decisions i >= 1 of a step (None: ``weight``). Late in a step the levers
            of p are weak, and a deadbeat re-plan of a small (e.g. noise-made) predicted error costs torques
            near u_max; a larger weight there leaves part of it to the next step's first decision. It changes
            the dominant multiplier (4e-5 -> 0.04 with 1.0), not the orbit.
        transition_weight: rho of the first decision of a transition step (None: ``weight``), >= 0.
    """

    name: ClassVar[str] = "torque_change"
    on: ClassVar[Literal["torso", "plan"]] = "plan"

    weight: float = 1e-4
    midstep_weight: float | None = None
    transition_weight: float | None = None

    def __post_init__(self) -> None:
        def weight(x: float | None, optional: bool = True) -> bool:
            return (optional and x is None) or (isinstance(x, (int, float)) and x >= 0 and math.isfinite(x))

        checks = {
            "weight": weight(self.weight, optional=False),
            "midstep_weight": weight(self.midstep_weight),
            "transition_weight": weight(self.transition_weight),
        }
        check_fields(self, checks)

    def at(self, first: bool, transition: bool = False) -> float:
        """rho of a decision: ``weight`` at the first decision of a step (``transition_weight``, if set, on a
        transition step), ``midstep_weight`` (if set) later."""
        if first:
            return (
                self.transition_weight if transition and self.transition_weight is not None else self.weight
            )
        return self.weight if self.midstep_weight is None else self.midstep_weight

    def term(self, context: TermContext) -> TorqueChangeTerm:
        """The term of one decision (class doc)."""
        return TorqueChangeTerm(self.at(context.first, context.transition), context.u_max, context.anchor)


class TorqueChangeTerm:
    """The rows of :class:`TorqueChange` at one decision (rho of that decision, u_max in N m, the anchor P_a:
    None for P_a = 0)."""

    def __init__(self, rho: float, u_max: float, anchor: np.ndarray | None = None) -> None:
        self.rho = float(rho)
        self.u_max = float(u_max)
        self.anchor = None if anchor is None else np.asarray(anchor, dtype=float)

    def _scale(self, samples: int) -> float:
        return self.rho / (samples * self.u_max**2)

    def _offset(self, P: np.ndarray) -> np.ndarray:
        return P if self.anchor is None else P - self.anchor

    def rows(self, plan: HorizonPrediction | Sensitivities, P: np.ndarray) -> Rows | None:
        """Its least-squares rows linearized around P (from the torque sensitivities at the samples)."""
        k_s = plan.sample_du.shape[0]
        if not (self.rho > 0 and k_s):
            return None
        du = plan.sample_du.reshape(-1, P.shape[0])
        b = np.zeros(du.shape[0]) if self.anchor is None else du @ self.anchor
        return du, b, np.full(du.shape[0], self._scale(k_s))

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        """Its share of the merit (with the torque Jacobian ``du`` of the linearization)."""
        if P is None or du is None or not du.shape[0] or not self.rho > 0:
            return []
        return [self._scale(du.shape[0]) * float(np.sum((du.reshape(-1, P.shape[0]) @ self._offset(P)) ** 2))]


@dataclass(frozen=True)
class Sensitivities:
    """The torque sensitivities du/dP at the constraint samples ((k, 2, n), N m per unit of P): what an effort
    term reads of a prediction, for the first guesses on the orbit's linearization
    (:meth:`lcw.rhc.RHCModel.orbit_guess`)."""

    sample_du: np.ndarray


@dataclass(frozen=True)
class LookAhead:
    """The look-ahead term of a 1-step horizon: the torso error after the *next* impact that the next step's
    p = 0 reference would leave, linearized on the designed orbit in the whole post-impact state,
    ``J_x (S1+ - S1^f) + J_s (S2+ - S2*)`` (:class:`lcw.rhc.linearization.OrbitLinearization`). A free step
    end moves S2+ (the impact map's velocities depend on the step angle), which the torso target alone does
    not see. Zero on the orbit. Needs a :class:`lcw.rhc.OneStepHorizon` (a two-step horizon predicts that
    impact itself).

    Attributes:
        weight: weight relative to the last impact's (dimensionless), > 0.
        transition_weight: the weight on a transition step (one that aims at a new orbit,
            :class:`TorqueChange`), >= 0 (0: no look-ahead on such a step); None: ``weight``. The look-ahead
            shapes the path of a transition step's Gauss-Newton: with it, a step from the 1.0 m/s orbit
            towards 1.05 m/s stops at a line search 8.6e-3 from its orbit, and none from 0.5 m/s towards 0.475
            m/s finds a physical plan.
    """

    name: ClassVar[str] = "look_ahead"
    on: ClassVar[Literal["torso", "plan"]] = "torso"

    weight: float = 1.0
    transition_weight: float | None = None

    def __post_init__(self) -> None:
        t = self.transition_weight
        checks = {
            "weight": isinstance(self.weight, (int, float))
            and self.weight > 0
            and math.isfinite(self.weight),
            "transition_weight": t is None or (isinstance(t, (int, float)) and t >= 0 and math.isfinite(t)),
        }
        check_fields(self, checks)

    def at(self, transition: bool) -> float:
        """The weight of a decision (of a transition step or not)."""
        return self.transition_weight if transition and self.transition_weight is not None else self.weight

    def term(self, context: TermContext) -> LookAheadTerm | None:
        """The term of one decision, None where its weight is 0."""
        weight = self.at(context.transition)
        if weight == 0.0:
            return None
        o = context.orbit
        return LookAheadTerm(weight, context.weights, context.linearization, o.q_plus, o.dq_plus, o.target)


class LookAheadTerm:
    """The rows of :class:`LookAhead`: the linearized torso error after the next impact, from the predicted
    post-impact state of the present step."""

    def __init__(
        self,
        weight: float,
        weights: np.ndarray,
        linearization: OrbitLinearization,
        q_plus: np.ndarray,
        dq_plus: np.ndarray,
        target: np.ndarray,
    ) -> None:
        self.weight = float(weight)
        self.weights = np.asarray(weights, dtype=float)
        self.linearization = linearization
        self.q_plus, self.dq_plus, self.target = q_plus, dq_plus, target

    def error(self, plan: HorizonPrediction) -> tuple[np.ndarray, np.ndarray] | None:
        """(e, de/dP): e = J_x (S1+ - S1^f) + J_s (S2+ - S2*), the linearized torso error after the next
        impact under the next step's p = 0 reference (rad, rad/s); None if the plan falls."""
        if plan.fell:
            return None
        one = plan.steps[0]
        if one.impact is None:
            return None
        _, J_s, J_x, _ = self.linearization.full_state()
        qp, dqp = one.impact.q_plus, one.impact.dq_plus
        ds = np.concatenate([qp[:2] - self.q_plus[:2], dqp[:2] - self.dq_plus[:2]])
        dx = np.array([qp[2], dqp[2]]) - self.target
        e = J_s @ ds + J_x @ dx
        n = plan.jacobians.shape[2]
        D = one.d_post[:, :n]
        de = J_s @ D[[0, 1, 3, 4]] + J_x @ D[[2, 5]]
        return e, de

    def rows(self, plan: HorizonPrediction, P: np.ndarray) -> Rows | None:
        """Its least-squares rows linearized around P."""
        look = self.error(plan)
        if look is None:
            return None
        e, de = look
        return de, de @ P - e, self.weights * self.weight

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        """Its share of the merit."""
        look = self.error(plan)
        return [] if look is None else [self.weight * float(np.sum(self.weights * look[0] ** 2))]
