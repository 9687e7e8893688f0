"""Closed-form three-link walker (Westervelt et al. 2007; Grizzle, Abba & Plestan 2001).

An independent implementation of the point-mass model in the paper's coordinates (see
:mod:`lcw.model` for the state layout). lcw computes its dynamics with Pinocchio from the URDF; this
module is the oracle the tests compare it with, and the baseline of the benchmarks.
"""

from __future__ import annotations

import numpy as np

from lcw.model.parameters import PAPER, WalkerParameters


class ClosedFormWalker:
    """M, N + G, G, M_e and J_2 of the three-link walker written out by hand."""

    def __init__(self, params: WalkerParameters = PAPER) -> None:
        self.params = params

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q), 3x3 (kg m^2)."""
        p = self.params
        m, MH, MT, r, l = p.m, p.MH, p.MT, p.r, p.l
        c12 = np.cos(q[0] - q[1])
        c13 = np.cos(q[0] - q[2])
        return np.array(
            [
                [(5 * m / 4 + MH + MT) * r**2, -m * r**2 * c12 / 2, MT * r * l * c13],
                [-m * r**2 * c12 / 2, m * r**2 / 4, 0.0],
                [MT * r * l * c13, 0.0, MT * l**2],
            ]
        )

    def coriolis(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """C(q, dq), 3x3, with N = C dq (kg m^2/s)."""
        p = self.params
        m, MT, r, l = p.m, p.MT, p.r, p.l
        s12 = np.sin(q[0] - q[1])
        s13 = np.sin(q[0] - q[2])
        C = np.zeros((3, 3))
        C[0, 1] = -m * r**2 * s12 * dq[1] / 2
        C[0, 2] = MT * r * l * s13 * dq[2]
        C[1, 0] = m * r**2 * s12 * dq[0] / 2
        C[2, 0] = -MT * r * l * s13 * dq[0]
        return C

    def gravity(self, q: np.ndarray) -> np.ndarray:
        """G(q) (N m)."""
        p = self.params
        m, MH, MT, r, l, g = p.m, p.MH, p.MT, p.r, p.l, p.g
        return np.array(
            [
                -(3 * m / 2 + MH + MT) * g * r * np.sin(q[0]),
                m * g * r * np.sin(q[1]) / 2,
                -MT * g * l * np.sin(q[2]),
            ]
        )

    def bias(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """N(q, dq) + G(q) (N m)."""
        return self.coriolis(q, dq) @ np.asarray(dq, dtype=float) + self.gravity(q)

    def input_matrix(self) -> np.ndarray:
        """S of eq. (1)."""
        return np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])

    def forward_dynamics(self, q: np.ndarray, dq: np.ndarray, u: np.ndarray) -> np.ndarray:
        """ddq = M^-1 (S u - N - G) (rad/s^2)."""
        return np.linalg.solve(self.mass_matrix(q), self.input_matrix() @ u - self.bias(q, dq))

    def extended_mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M_e of eq. (3), 5x5, order (q1, q2, q3, x_f, y_f)."""
        p = self.params
        m, MH, MT, r, l = p.m, p.MH, p.MT, p.r, p.l
        a = 3 * m / 2 + MH + MT
        Me = np.zeros((5, 5))
        Me[:3, :3] = self.mass_matrix(q)
        coupling = np.array(
            [
                [a * r * np.cos(q[0]), -a * r * np.sin(q[0])],
                [-m * r * np.cos(q[1]) / 2, m * r * np.sin(q[1]) / 2],
                [MT * l * np.cos(q[2]), -MT * l * np.sin(q[2])],
            ]
        )
        Me[:3, 3:] = coupling
        Me[3:, :3] = coupling.T
        Me[3:, 3:] = (2 * m + MH + MT) * np.eye(2)
        return Me

    def swing_foot_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J_2, 2x5."""
        r = self.params.r
        return np.array(
            [
                [r * np.cos(q[0]), -r * np.cos(q[1]), 0.0, 1.0, 0.0],
                [-r * np.sin(q[0]), r * np.sin(q[1]), 0.0, 0.0, 1.0],
            ]
        )
