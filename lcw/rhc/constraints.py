"""The constraints of the decision problem (eq. 20): rows ``l <= C P <= u`` of the QP of one Gauss-Newton
step, and the physical check of a plan.

The trust region and bounds of P (:class:`ParameterBox`) are always there. The terms of
:attr:`lcw.rhc.RHCSettings.constraints`, each a frozen settings object that is also its own term (a
:class:`ConstraintTerm`), add rows linearized at the constraint samples of the plan: the hip torques
(:class:`TorqueRows`), the stance contact (:class:`ContactRows`), the swing foot's approach to the ground
(:class:`GuardRows`) and the trailing foot's lift-off at the planned impact (:class:`LiftOffRows`). The QP
plans with the physical limits (:class:`lcw.model.PhysicalLimits`) less the
terms' margins, which absorb linearization and sampling; each term also checks the nonlinear prediction
against the limits themselves, and a plan is accepted only if every term finds it physical. Without
terms the QP has the box only, and every plan that stands is physical.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from lcw.errors import ControllerError, check_fields
from lcw.model.parameters import PhysicalLimits, WalkerParameters
from lcw.planning.horizon import HorizonPrediction
from lcw.planning.prediction import Prediction

MAX_LIFT_OFF_MARGIN = 1.0
"""The largest lift-off margin of :class:`LiftOffRows` (m/s): a trailing foot leaving the ground faster is no
walking gait of lcw's walker (0.21 m/s on the designed orbit)."""

LinearRows = tuple[np.ndarray, np.ndarray, float | np.ndarray, float | np.ndarray]
"""Linearized constraint rows (D, value at P, lower, upper): ``lower <= value + D (P' - P) <= upper``."""


class RowContext(Protocol):
    """What a constraint term reads of the decision problem (:class:`lcw.rhc.DecisionProblem`), read-only."""

    @property
    def limits(self) -> PhysicalLimits:
        """The physical limits the plan must respect."""

    @property
    def params(self) -> WalkerParameters:
        """The walker's parameters the plan is predicted with."""

    @property
    def disturbance(self) -> float:
        """delta, the torque on the unactuated row the predictions use (N m)."""

    @property
    def slope_forces(self) -> bool:
        """Whether the contact rows read the disturbance as a ground slope."""


@runtime_checkable
class ConstraintTerm(Protocol):
    """A constraint term (module doc); ``name`` names it in overrides (``--set NAME.FIELD=VALUE``)."""

    name: ClassVar[str]

    def check(self, limits: PhysicalLimits) -> None:
        """Raise :class:`lcw.errors.ControllerError` if its margins do not fit within ``limits``."""

    def row_count(self, samples: int) -> int:
        """Rows it adds for a horizon of ``samples`` constraint samples."""

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: RowContext) -> list[LinearRows]:
        """Its linearized rows at P."""

    def violation(self, plan: HorizonPrediction, problem: RowContext) -> list[float]:
        """How far the nonlinear prediction is from physical by this term (<= 0: physical)."""


class ParameterBox:
    """The trust region and the bounds of P: ``max(P - trust, -bound) <= P' <= min(P + trust, bound)`` per
    entry (rad, rad/s); the end parameters can be frozen where they are (while planning one step ahead
    only)."""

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


def _margin(x: object, positive: bool = False) -> bool:
    ok = isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
    return ok and (x > 0 if positive else x >= 0)  # type: ignore[operator]


@dataclass(frozen=True)
class TorqueRows:
    """|u_j| <= u_max - margin at every sample (two rows per sample); the check: |u| <= u_max.

    Attributes:
        margin: the torque margin (N m), >= 0 and below u_max.
    """

    name: ClassVar[str] = "torque"

    margin: float = 10.0

    def __post_init__(self) -> None:
        check_fields(self, {"margin": _margin(self.margin)})

    def check(self, limits: PhysicalLimits) -> None:
        """The margin is below u_max."""
        if not self.margin < limits.u_max:
            raise ControllerError(
                f"TorqueRows.margin {self.margin} N m must be below u_max = {limits.u_max} N m"
            )

    def row_count(self, samples: int) -> int:
        """Two rows per sample."""
        return 2 * samples

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: RowContext) -> list[LinearRows]:
        """Its linearized rows at P."""
        u_lim = problem.limits.u_max - self.margin
        du, u0 = plan.sample_du, plan.sample_u
        return [(du[:, 0], u0[:, 0], -u_lim, u_lim), (du[:, 1], u0[:, 1], -u_lim, u_lim)]

    def violation(self, plan: HorizonPrediction, problem: RowContext) -> list[float]:
        """The largest |u| above u_max, relative to u_max."""
        u_max = problem.limits.u_max
        return [(float(np.max(np.abs(plan.sample_u))) - u_max) / u_max]


@dataclass(frozen=True)
class ContactRows:
    """The stance contact at every sample, F_n >= min_normal_force and |F_t| <= (mu - friction_margin) F_n
    (three rows per sample); the nonlinear check: F_n > 0 and |F_t| <= mu F_n at the samples, and at the
    impacts of the horizon an impulse that pushes up within the friction cone with the trailing foot
    lifting off.

    Attributes:
        friction_margin: subtracted from mu in the rows (dimensionless), >= 0 and below mu.
        min_normal_force: F_n >= this in the rows (N), >= 0.
    """

    name: ClassVar[str] = "contact"

    friction_margin: float = 0.1
    min_normal_force: float = 10.0

    def __post_init__(self) -> None:
        checks = {
            "friction_margin": _margin(self.friction_margin),
            "min_normal_force": _margin(self.min_normal_force),
        }
        check_fields(self, checks)

    def check(self, limits: PhysicalLimits) -> None:
        """The friction margin is below mu."""
        if not self.friction_margin < limits.mu:
            raise ControllerError(
                f"ContactRows.friction_margin {self.friction_margin} must be below mu = {limits.mu}"
            )

    def row_count(self, samples: int) -> int:
        """Three rows per sample."""
        return 3 * samples

    def forces(self, plan: HorizonPrediction, problem: RowContext) -> np.ndarray:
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

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: RowContext) -> list[LinearRows]:
        """Its linearized rows at P."""
        mu = problem.limits.mu - self.friction_margin
        far = math.inf  # one-sided rows
        dF, F0 = plan.sample_dforce, self.forces(plan, problem)
        return [
            (dF[:, 1], F0[:, 1], self.min_normal_force, far),
            (dF[:, 0] - mu * dF[:, 1], F0[:, 0] - mu * F0[:, 1], -far, 0.0),
            (dF[:, 0] + mu * dF[:, 1], F0[:, 0] + mu * F0[:, 1], 0.0, far),
        ]

    def violation(self, plan: HorizonPrediction, problem: RowContext) -> list[float]:
        """A pulling normal force and the friction excess, relative to the weight; 1 for an impact that pulls
        or slips, or whose trailing foot does not lift off."""
        p = problem.params
        weight = p.total_mass * p.g
        mu = problem.limits.mu
        fx, fy = self.forces(plan, problem).T
        parts = [float(np.max(-fy)) / weight, float(np.max(np.abs(fx) - mu * fy)) / weight]
        for st in plan.steps:
            if st.impact is None or not st.impact.lifts_off or not st.impact.friction_ratio <= mu:
                parts.append(1.0)
        return parts


@dataclass(frozen=True)
class GuardRows:
    """No early impact: on the final approach (the samples before the planned impact where the swing foot is
    ahead, q1 > q2, and above the ground, q1 + q2 < 0) it stays above the ground, q1 + q2 <= -clearance
    (exact rows: z2 is affine in P); and the swing foot comes down at the planned impact,
    dq1 + dq2 >= min_approach_rate (one row). The check: no early crossing, a swing foot coming down.

    Attributes:
        clearance: q1 + q2 <= -clearance on the final approach (rad), >= 0.
        min_approach_rate: dq1 + dq2 >= this at the planned impact (rad/s), > 0.
    """

    name: ClassVar[str] = "guard"

    clearance: float = 1e-3
    min_approach_rate: float = 0.1

    def __post_init__(self) -> None:
        checks = {
            "clearance": _margin(self.clearance),
            "min_approach_rate": _margin(self.min_approach_rate, True),
        }
        check_fields(self, checks)

    def check(self, limits: PhysicalLimits) -> None:
        """Nothing to fit: its rows are kinematic."""

    def row_count(self, samples: int) -> int:
        """One row per sample and one at the impact."""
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

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: RowContext) -> list[LinearRows]:
        """Its linearized rows at P."""
        far = math.inf
        zq = plan.sample_q
        ahead = self.final_approach(plan)
        dsum = plan.sample_dz2[:, 0] + plan.sample_dz2[:, 1]
        dsum = np.where(ahead[:, None], dsum, 0.0)
        return [
            (dsum, np.where(ahead, zq[:, 0] + zq[:, 1], 0.0), -far, -self.clearance),
            (plan.d_end_rate[None], np.array([plan.end_rate]), self.min_approach_rate, far),
        ]

    def violation(self, plan: HorizonPrediction, problem: RowContext) -> list[float]:
        """1 for an early crossing or a swing foot that does not come down."""
        return [1.0] if np.any(self.early_crossings(plan)) or not plan.end_rate > 0.0 else []


@dataclass(frozen=True)
class LiftOffRows:
    """The trailing foot lifts off at the planned impact with a margin: its vertical velocity just after the
    present step's planned impact (the impact map of eq. (7) and the relabeling (8)-(10) at the predicted
    pre-impact state), ``v_y+ >= margin`` (one row, linearized in P); the check: ``v_y+ > 0`` at every impact
    of the horizon.

    The simulator ends a walk whose trailing foot does not leave the ground (``v_y+ <= 0``). The other rows
    only ask for ``v_y+ > 0`` of the nonlinear prediction, so a plan may put the planned impact right at the
    edge, and a touchdown on a plant other than the believed one then fails to lift off: with the plant's
    torso at 7 kg and the model's at 10 kg, the recommended settings' last plan of step 1 without this row
    predicted 0.022 m/s and the trailing foot left at -0.028 m/s (docs/rhc.md). The margin keeps the
    planned lift-off that far from the edge; on the designed orbit ``v_y+`` is 0.21 m/s, so a margin below
    that leaves the orbit alone. With the new stance
    foot pinned, ``v_y+ = r (sin q2+ dq2+ - sin q1+ dq1+)`` on the relabeled post-impact state, whose
    derivative in P the prediction gives (:attr:`lcw.planning.Prediction.d_post`); the row's value is the
    impact map's own.

    A plan made long before its impact is made again at every later decision; the impact that happens is
    the last plans'. With ``window`` the row holds only at the decisions within that time of the planned
    impact, and the earlier ones keep the step end free to move (a mid-step plan may pass through a low
    lift-off on its way to another foot placement).

    Attributes:
        margin: v_y+ >= margin at the planned impact (m/s), >= 0 and below :data:`MAX_LIFT_OFF_MARGIN`.
        window: the row holds at the decisions whose planned impact is at most this far ahead (s), > 0
            (inf: at every decision).
    """

    name: ClassVar[str] = "lift_off"

    margin: float = 0.1
    window: float = math.inf

    def __post_init__(self) -> None:
        window = self.window
        checks = {
            "margin": _margin(self.margin) and self.margin < MAX_LIFT_OFF_MARGIN,
            "window": isinstance(window, (int, float)) and not isinstance(window, bool) and window > 0,
        }
        check_fields(self, checks)

    def check(self, limits: PhysicalLimits) -> None:
        """Nothing to fit: the physical limit is v_y+ > 0."""

    def row_count(self, samples: int) -> int:
        """One row, at the present step's planned impact."""
        return 1

    @staticmethod
    def lift_off(step: Prediction, r: float) -> tuple[float, np.ndarray]:
        """(v_y+ in m/s, its derivative in the prediction's directions) at the planned impact of ``step``
        (not fallen), on legs of length ``r`` (m)."""
        imp = step.impact
        assert imp is not None  # a prediction that did not fall ends in its impact
        q, dq = imp.q_plus, imp.dq_plus
        s1, s2, c1, c2 = math.sin(q[0]), math.sin(q[1]), math.cos(q[0]), math.cos(q[1])
        grad = r * np.array([-c1 * dq[0], c2 * dq[1], 0.0, -s1, s2, 0.0])
        return float(imp.trailing_foot_velocity[1]), grad @ step.d_post

    def rows(self, plan: HorizonPrediction, P: np.ndarray, problem: RowContext) -> list[LinearRows]:
        """Its linearized row at P (none for a plan that falls or whose impact is beyond the window)."""
        if plan.fell or not plan.references[0].eta <= self.window:
            return []
        value, grad = self.lift_off(plan.steps[0], problem.params.r)
        D = np.zeros((1, P.shape[0]))
        D[0, : grad.shape[0]] = grad
        return [(D, np.array([value]), self.margin, math.inf)]

    def violation(self, plan: HorizonPrediction, problem: RowContext) -> list[float]:
        """1 for an impact of the horizon whose trailing foot does not lift off."""
        return [1.0] if any(st.impact is None or not st.impact.lifts_off for st in plan.steps) else []


PLAN_CONSTRAINTS: tuple[ConstraintTerm, ...] = (TorqueRows(), ContactRows(), GuardRows())
"""The paper's constraints with lcw's default margins: torque, contact and guard rows, in this order."""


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
