"""The terms of the decision problem (eq. 20), each adding its own rows to the QP of one Gauss-Newton step.

The objective is the weighted least squares ``sum_m w_m ||psi+_m - S1^f||_Q^2`` (:class:`Target`), with
optional terms: the torque change a plan asks of the hips (:class:`TorqueChange`) and a look-ahead on the
torso error the next step would inherit (:class:`LookAhead`); the regularization ``||P||_R^2`` is the QP's
own. Each objective term gives its linearized rows ``(A, b, weights)`` around the present P, and its share
of the *merit*, the same objective evaluated on the nonlinear prediction (the line search compares merits).
Terms on the predicted torso are *error* terms, terms on P *effort* terms:
``merit = ||P||_R^2 + effort terms + error terms``.

The constraints are rows ``l <= C P <= u``: the trust region and bounds of P (:class:`ParameterBox`), and,
linearized at the constraint samples of the plan (:class:`PlanConstraints`), the hip torques
(:class:`TorqueRows`), the stance contact (:class:`ContactRows`) and the swing foot's approach to the ground
(:class:`GuardRows`). Each constraint term also checks the nonlinear prediction: a plan is accepted only if
every term finds it physical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Protocol

import numpy as np

from lcw.errors import ControllerError
from lcw.planning.horizon import HorizonPrediction
from lcw.rhc.qp import SoftRows

if TYPE_CHECKING:
    from lcw.rhc.guesses import OrbitLinearization
    from lcw.rhc.problem import DecisionProblem

Rows = tuple[np.ndarray, np.ndarray, np.ndarray]
"""Least-squares rows (A, b, weights): the term is ``sum_i weights_i (A_i P - b_i)^2``."""
LinearRows = tuple[np.ndarray, np.ndarray, float | np.ndarray, float | np.ndarray]
"""Linearized constraint rows (D, value at P, lower, upper): ``lower <= value + D (P' - P) <= upper``."""


def _check(owner: str, checks: dict[str, bool], values: object) -> None:
    for name, ok in checks.items():
        if not ok:
            raise ControllerError(f"{owner}.{name} out of range: {getattr(values, name)!r}")


# ---------------------------------------------------------------------------------------- settings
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
            near u_max; a larger weight there leaves part of it to the next step's first decision
            (docs/noise.md). It changes the dominant multiplier (4e-5 -> 0.04 with 1.0), not the orbit.
        transition_weight: rho of the first decision of a transition step (None: ``weight``), >= 0.
    """

    weight: float = 1e-4
    midstep_weight: float | None = None
    transition_weight: float | None = None

    def __post_init__(self) -> None:
        m, t = self.midstep_weight, self.transition_weight
        _check(
            "TorqueChange",
            {
                "weight": self.weight >= 0 and math.isfinite(self.weight),
                "midstep_weight": m is None or (m >= 0 and math.isfinite(m)),
                "transition_weight": t is None or (t >= 0 and math.isfinite(t)),
            },
            self,
        )

    def at(self, first: bool, transition: bool = False) -> float:
        """rho of a decision: ``weight`` at the first decision of a step (``transition_weight``, if set, on a
        transition step), ``midstep_weight`` (if set) later."""
        if first:
            return (
                self.transition_weight if transition and self.transition_weight is not None else self.weight
            )
        return self.weight if self.midstep_weight is None else self.midstep_weight


@dataclass(frozen=True)
class LookAhead:
    """The look-ahead term of a 1-step horizon: the torso error after the *next* impact that the next step's
    p = 0 reference would leave, linearized on the designed orbit in the whole post-impact state,
    ``J_x (S1+ - S1^f) + J_s (S2+ - S2*)`` (:class:`lcw.rhc.guesses.OrbitLinearization`). A free step end moves
    S2+ (the impact map's velocities depend on the step angle), which the torso target alone does not see.
    Zero on the orbit.

    Attributes:
        weight: weight relative to the last impact's (dimensionless), > 0.
        transition_weight: the weight on a transition step (one that aims at a new orbit,
            :class:`TorqueChange`), >= 0 (0: no look-ahead on such a step); None: ``weight``. The look-ahead
            shapes the path of a transition step's Gauss-Newton: with it, a step from the 1.0 m/s orbit
            towards 1.05 m/s stops at a line search 8.6e-3 from its orbit, and none from 0.5 m/s towards 0.475
            m/s finds a physical plan (docs/gait_family.md).
    """

    weight: float = 1.0
    transition_weight: float | None = None

    def __post_init__(self) -> None:
        t = self.transition_weight
        _check(
            "LookAhead",
            {
                "weight": self.weight > 0 and math.isfinite(self.weight),
                "transition_weight": t is None or (t >= 0 and math.isfinite(t)),
            },
            self,
        )

    def at(self, transition: bool) -> float:
        """The weight of a decision (of a transition step or not)."""
        return self.transition_weight if transition and self.transition_weight is not None else self.weight


@dataclass(frozen=True)
class PlanConstraints:
    """The linearized torque and contact constraints of the QP and the physical check of a plan.

    The QP plans with the physical limits (:class:`lcw.model.PhysicalLimits`) less these margins, which
    absorb linearization and sampling; a plan is accepted only if its nonlinear prediction respects the
    limits themselves, F_n > 0, no early impact, the swing foot coming down, and an impact that pushes up
    within the friction cone with the trailing foot lifting off.

    Attributes:
        torque_margin: |u| <= u_max - torque_margin (N m), >= 0.
        friction_margin: |F_t| <= (mu - friction_margin) F_n, >= 0.
        min_normal_force: F_n >= this (N), >= 0.
        guard_clearance: at the samples before the planned impact where the swing foot is ahead (q1 > q2),
            q1 + q2 <= -guard_clearance (rad): the swing foot stays above the ground, no early impact.
        min_approach_rate: dq1 + dq2 >= this at the planned impact (rad/s), > 0: the swing foot comes down.
        violated: how a sample row that the plan being improved already violates enters the QP of the next
            Gauss-Newton step. None: relaxed to "no worse than now" (the QP stays feasible at that plan, and
            cannot trade the violation away). A :class:`lcw.rhc.qp.SoftRows` penalty: if that plan is
            unphysical (its nonlinear prediction breaks a physical limit), the row keeps its bound, softened
            by the QP's slack with that penalty (exact: with a linear weight above the rows' multipliers the
            step is the hard one whenever the hard rows can be met), and the line search also takes a step
            that makes the prediction less unphysical. Steps from physical plans are the same either way.
    """

    torque_margin: float = 10.0
    friction_margin: float = 0.1
    min_normal_force: float = 10.0
    guard_clearance: float = 1e-3
    min_approach_rate: float = 0.1
    violated: SoftRows | None = None

    def __post_init__(self) -> None:
        _check(
            "PlanConstraints",
            {
                "torque_margin": self.torque_margin >= 0 and math.isfinite(self.torque_margin),
                "friction_margin": self.friction_margin >= 0 and math.isfinite(self.friction_margin),
                "min_normal_force": self.min_normal_force >= 0 and math.isfinite(self.min_normal_force),
                "guard_clearance": self.guard_clearance >= 0 and math.isfinite(self.guard_clearance),
                "min_approach_rate": self.min_approach_rate > 0 and math.isfinite(self.min_approach_rate),
                "violated": self.violated is None or isinstance(self.violated, SoftRows),
            },
            self,
        )

    def terms(self) -> tuple[ConstraintTerm, ...]:
        """The constraint terms, in the order of their rows."""
        return (TorqueRows(self), ContactRows(self), GuardRows(self))


# ---------------------------------------------------------------------------------------- objective
class ObjectiveTerm(Protocol):
    """A term of the objective (module doc)."""

    def rows(self, plan: HorizonPrediction, P: np.ndarray) -> Rows | None:
        """Its least-squares rows linearized around P (None: none here)."""

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        """Its share of the merit, as the summands in the order they are added."""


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
        m = plan.torso_plus.shape[0]
        parts = []
        for k in range(m):
            e = plan.torso_plus[k] - self.target
            parts.append(self._weight(k, m) * float(np.sum(self.weights * e**2)))
        return parts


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

    def rows(self, plan: HorizonPrediction, P: np.ndarray) -> Rows | None:
        k_s = plan.sample_du.shape[0]
        if not (self.rho > 0 and k_s):
            return None
        du = plan.sample_du.reshape(-1, P.shape[0])
        b = np.zeros(du.shape[0]) if self.anchor is None else du @ self.anchor
        return du, b, np.full(du.shape[0], self._scale(k_s))

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        if P is None or du is None or not du.shape[0] or not self.rho > 0:
            return []
        return [self._scale(du.shape[0]) * float(np.sum((du.reshape(-1, P.shape[0]) @ self._offset(P)) ** 2))]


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
        """(e, de/dP): e = J_x (S1+ - S1^f) + J_s (S2+ - S2*), the linearized torso error after the next impact
        under the next step's p = 0 reference (rad, rad/s); None if the plan falls."""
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
        look = self.error(plan)
        if look is None:
            return None
        e, de = look
        return de, de @ P - e, self.weights * self.weight

    def merit(self, plan: HorizonPrediction, P: np.ndarray | None, du: np.ndarray | None) -> list[float]:
        look = self.error(plan)
        return [] if look is None else [self.weight * float(np.sum(self.weights * look[0] ** 2))]


# ---------------------------------------------------------------------------------------- constraints
class ParameterBox:
    """The trust region and the bounds of P: ``max(P - trust, -bound) <= P' <= min(P + trust, bound)`` per
    entry (rad, rad/s); the end parameters can be frozen where they are (while planning one step ahead only)."""

    def __init__(self, trust: np.ndarray, bound: np.ndarray, end: slice | None) -> None:
        self.trust = np.asarray(trust, dtype=float)
        self.bound = np.asarray(bound, dtype=float)
        self.end = end

    def limits(self, P: np.ndarray, freeze_end: bool) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) of the box around P."""
        up_p = np.minimum(P + self.trust, self.bound)
        lo_p = np.minimum(np.maximum(P - self.trust, -self.bound), up_p)
        if freeze_end and self.end is not None:
            lo_p[self.end] = up_p[self.end] = P[self.end]
        return lo_p, up_p


class ConstraintTerm(Protocol):
    """A term of the constraints (module doc)."""

    def row_count(self, samples: int) -> int:
        """Rows it adds for a horizon of ``samples`` constraint samples."""

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: DecisionProblem) -> list[LinearRows]:
        """Its linearized rows at P."""

    def violation(self, plan: HorizonPrediction, problem: DecisionProblem) -> list[float]:
        """How far the nonlinear prediction is from physical by this term (<= 0: physical)."""


class TorqueRows:
    """|u_j| <= u_max - torque_margin at every sample (two rows per sample)."""

    def __init__(self, settings: PlanConstraints) -> None:
        self.settings = settings

    def row_count(self, samples: int) -> int:
        return 2 * samples

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: DecisionProblem) -> list[LinearRows]:
        u_lim = problem.limits.u_max - self.settings.torque_margin
        du, u0 = plan.sample_du, plan.sample_u
        return [(du[:, 0], u0[:, 0], -u_lim, u_lim), (du[:, 1], u0[:, 1], -u_lim, u_lim)]

    def violation(self, plan: HorizonPrediction, problem: DecisionProblem) -> list[float]:
        u_max = problem.limits.u_max
        return [(float(np.max(np.abs(plan.sample_u))) - u_max) / u_max]


class ContactRows:
    """The stance contact at every sample, F_n >= min_normal_force and |F_t| <= (mu - friction_margin) F_n
    (three rows per sample); the nonlinear check adds the impacts of the horizon (pushing up within the
    friction cone, the trailing foot lifting off)."""

    def __init__(self, settings: PlanConstraints) -> None:
        self.settings = settings

    def row_count(self, samples: int) -> int:
        return 3 * samples

    def forces(self, plan: HorizonPrediction, problem: DecisionProblem) -> np.ndarray:
        """(k, 2) stance-foot reaction (F_x, F_y) at the plan's samples (N); when the problem reads its
        disturbance as a slope (:attr:`lcw.rhc.DisturbanceObserver.slope_forces`) and delta != 0, F_x less
        the slope's gravity component delta / y_c."""
        F = plan.sample_force
        delta = problem.disturbance
        if not (problem.slope_forces and delta != 0.0 and F.shape[0]):
            return F
        p = problem.params
        c = np.cos(plan.sample_q)
        y_c = (
            p.m * 0.5 * p.r * c[:, 0]
            + p.MH * p.r * c[:, 0]
            + p.m * (p.r * c[:, 0] - 0.5 * p.r * c[:, 1])
            + p.MT * (p.r * c[:, 0] + p.l * c[:, 2])
        ) / p.total_mass
        out = F.copy()
        out[:, 0] -= delta / y_c
        return out

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: DecisionProblem) -> list[LinearRows]:
        s = self.settings
        mu = problem.limits.mu - s.friction_margin
        far = math.inf  # one-sided rows
        dF, F0 = plan.sample_dforce, self.forces(plan, problem)
        return [
            (dF[:, 1], F0[:, 1], s.min_normal_force, far),
            (dF[:, 0] - mu * dF[:, 1], F0[:, 0] - mu * F0[:, 1], -far, 0.0),
            (dF[:, 0] + mu * dF[:, 1], F0[:, 0] + mu * F0[:, 1], 0.0, far),
        ]

    def violation(self, plan: HorizonPrediction, problem: DecisionProblem) -> list[float]:
        p = problem.params
        weight = p.total_mass * p.g
        mu = problem.limits.mu
        fx, fy = self.forces(plan, problem).T
        parts = [float(np.max(-fy)) / weight, float(np.max(np.abs(fx) - mu * fy)) / weight]
        for st in plan.steps:
            if st.impact is None or not st.impact.lifts_off or not st.impact.friction_ratio <= mu:
                parts.append(1.0)
        return parts


class GuardRows:
    """No early impact: on the final approach (the samples before the planned impact where the swing foot is
    ahead, q1 > q2, and above the ground, q1 + q2 < 0) it stays above the ground, q1 + q2 <= -clearance
    (exact rows: z2 is affine in P); and the swing foot comes down at the planned impact,
    dq1 + dq2 >= min_approach_rate (one row)."""

    def __init__(self, settings: PlanConstraints) -> None:
        self.settings = settings

    def row_count(self, samples: int) -> int:
        return samples + 1

    @staticmethod
    def final_approach(plan: HorizonPrediction) -> np.ndarray:
        """Mask of the samples of each step's final approach: the longest run of samples just before the
        planned impact with the swing foot ahead (q1 > q2) and above the ground (q1 + q2 < 0)."""
        zq = plan.sample_q
        k = zq.shape[0]
        mask = np.zeros(k, bool)
        ends = np.flatnonzero(plan.sample_last)
        for e in ends:
            j = e - 1
            while j >= 0 and not plan.sample_last[j] and zq[j, 0] > zq[j, 1] and zq[j, 0] + zq[j, 1] < 0.0:
                mask[j] = True
                j -= 1
        return mask

    @staticmethod
    def early_crossings(plan: HorizonPrediction) -> np.ndarray:
        """Samples where the planned swing foot, ahead (q1 > q2), reaches the ground from above (q1 + q2
        crosses 0 upward) before the planned impact: the simulator would see an early impact there."""
        zq = plan.sample_q
        total = zq[:, 0] + zq[:, 1]
        ahead = zq[:, 0] > zq[:, 1]
        prev_ok = np.concatenate([[False], ~plan.sample_last[:-1]])  # j-1 in the same step
        prev_total = np.concatenate([[0.0], total[:-1]])
        return prev_ok & ~plan.sample_last & ahead & (prev_total < 0.0) & (total >= 0.0)

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: DecisionProblem) -> list[LinearRows]:
        far = math.inf
        zq = plan.sample_q
        ahead = self.final_approach(plan)
        dsum = plan.sample_dz2[:, 0] + plan.sample_dz2[:, 1]
        dsum = np.where(ahead[:, None], dsum, 0.0)
        return [
            (dsum, np.where(ahead, zq[:, 0] + zq[:, 1], 0.0), -far, -self.settings.guard_clearance),
            (plan.d_end_rate[None], np.array([plan.end_rate]), self.settings.min_approach_rate, far),
        ]

    def violation(self, plan: HorizonPrediction, problem: DecisionProblem) -> list[float]:
        return [1.0] if np.any(self.early_crossings(plan)) or not plan.end_rate > 0.0 else []


def drop_implied_rows(
    C: np.ndarray, lo: np.ndarray, up: np.ndarray, lo_p: np.ndarray, up_p: np.ndarray, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Replace the sample rows (after the first n, the box rows lo_p <= P <= up_p) that no P in the box
    can violate by empty rows (0 in [-1, 1]): the same feasible set, a much smaller problem for ProxQP
    (most torque and contact rows are far from their bounds within one trust region)."""
    D = C[n:]
    hi = np.maximum(D * lo_p, D * up_p).sum(axis=1)  # max of D P over the box
    low = np.minimum(D * lo_p, D * up_p).sum(axis=1)
    slack = 1e-9 * (1.0 + np.abs(D).sum(axis=1))
    redundant = (low >= lo[n:] + slack) & (hi <= up[n:] - slack)
    if np.any(redundant):
        C = C.copy()
        lo, up = lo.copy(), up.copy()
        idx = n + np.flatnonzero(redundant)
        C[idx] = 0.0
        lo[idx] = -1.0
        up[idx] = 1.0
    return C, lo, up
