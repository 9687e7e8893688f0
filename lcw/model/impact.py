"""The impact map: the constrained projection of eq. (7) and the relabeling of eqs. (8)-(10).

This module is plain linear algebra, independent of the walker: :func:`constrained_impact` applies to
any robot given its (extended) mass matrix and the Jacobian of the landing contact point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

RELABEL = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
"""R of eq. (8) on q = (q1, q2, q3): the swing leg becomes the stance leg and vice versa; the torso
angle is unchanged (absolute angles need no offset). R is an involution: R @ R = I."""


def constrained_impact(M: np.ndarray, J: np.ndarray, dq_minus: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (7): velocity just after a perfectly inelastic impact and the contact impulse.

    Solves eqs. (4) and (6): ``M (dq+ - dq-) = J^T lam`` and ``J dq+ = 0``, i.e.::

        dq+ = [I - M^-1 J^T (J M^-1 J^T)^-1 J] dq-,      lam = -(J M^-1 J^T)^-1 J dq-

    Args:
        M: (n, n) symmetric positive-definite mass matrix at the impact configuration (kg, kg m, kg m^2).
        J: (k, n) Jacobian of the landing contact point, with full row rank k (k = 2 for a planar point foot).
        dq_minus: (n,) generalized velocity just before impact.

    Returns:
        (dq_plus, lam): the velocity just after impact and the impulse of the ground on the contact point
        (N s), with the physical sign (the paper writes lam without the minus; this is the impulse that
        enters eq. (4) as ``J^T lam``).
    """
    M = np.asarray(M, dtype=float)
    J = np.atleast_2d(np.asarray(J, dtype=float))
    dq_minus = np.asarray(dq_minus, dtype=float)
    n = M.shape[0]
    if M.shape != (n, n) or J.shape[1] != n or dq_minus.shape != (n,):
        raise ValueError(f"shapes do not match: M {M.shape}, J {J.shape}, dq- {dq_minus.shape}")
    chol = np.linalg.cholesky(M)  # raises LinAlgError if M is not positive definite
    MinvJT = np.linalg.solve(chol.T, np.linalg.solve(chol, J.T))
    delassus = J @ MinvJT
    if np.linalg.matrix_rank(delassus) < J.shape[0]:
        raise ValueError(
            f"the contact Jacobian is rank deficient (rank {np.linalg.matrix_rank(J)} < {J.shape[0]})"
        )
    lam = -np.linalg.solve(delassus, J @ dq_minus)
    dq_plus = dq_minus + MinvJT @ lam
    return dq_plus, lam


def relabel(q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (8): swap the roles of the legs, (q1, q2, q3) -> (q2, q1, q3), for positions and velocities."""
    return RELABEL @ np.asarray(q, dtype=float), RELABEL @ np.asarray(dq, dtype=float)


@dataclass(frozen=True)
class ImpactResult:
    """The impact of the swing foot, eqs. (7)-(10), in the paper's coordinates.

    Attributes:
        q_minus, dq_minus: state just before impact (rad, rad/s), old labels.
        q_plus, dq_plus: state just after impact, relabeled by eq. (8) (rad, rad/s).
        dqe_plus: the 5-vector (dq1, dq2, dq3, dx_f, dy_f)+ of eq. (7) before relabeling (rad/s, m/s).
        impulse: (F_x, F_y) impulse of the ground on the landing foot (N s); F_y > 0 pushes up.
        trailing_foot_velocity: (vx, vy) of the old stance foot just after impact (m/s); it lifts off
            when vy > 0.
    """

    q_minus: np.ndarray
    dq_minus: np.ndarray
    q_plus: np.ndarray
    dq_plus: np.ndarray
    dqe_plus: np.ndarray
    impulse: np.ndarray
    trailing_foot_velocity: np.ndarray

    @property
    def friction_ratio(self) -> float:
        """|impulse_x / impulse_y|, the friction the impact needs (inf if the impulse does not push up)."""
        fx, fy = self.impulse
        return abs(fx) / fy if fy > 0.0 else float("inf")

    @property
    def lifts_off(self) -> bool:
        """True if the trailing foot leaves the ground just after impact (vertical speed > 0)."""
        return bool(self.trailing_foot_velocity[1] > 0.0)
