"""Single-support inverse dynamics with derivatives, in the paper's coordinates (eqs. 1-2).

The controller needs, along a planned step, three things that all come out of one Pinocchio RNEA of the
extended 5-DOF model (:attr:`lcw.model.Walker.model`) evaluated with the stance foot at rest,
``ddqe = (ddq, 0, 0)``:

- the generalized forces ``M ddq + N + G`` (rows 0-2); since ``S = [[1, 0], [0, 1], [-1, -1]]`` the hip
  torques that produce ddq are rows 0 and 1, ``u = (tau_0, tau_1)``;
- the unactuated combination ``a^T (M ddq + N + G)`` with ``a = (1, 1, 1)`` (the angular momentum balance
  about the stance foot, the only row of eq. (1) the inputs do not enter): it must vanish;
- the ground reaction ``(F_x, F_y)`` on the stance foot (rows 3-4, the lambda of eq. 2).

``pinocchio.computeRNEADerivatives`` gives their exact partial derivatives in q, dq and ddq; the prediction
(:mod:`lcw.planning.prediction`) uses them for its forward sensitivities and the QP (:mod:`lcw.rhc.qp`) for
its linearized torque and contact constraints. The map from paper coordinates to Pinocchio's is the constant
linear map of :meth:`lcw.model.Walker.pinocchio_configuration`; it is recovered here once, column by column.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from lcw.model.walker import Walker


@dataclass(frozen=True)
class InverseDynamics:
    """RNEA of the extended model at one single-support state, rows (Q1, Q2, Q3, F_x, F_y).

    Attributes:
        tau: (5,) rows 0-2 ``M ddq + N + G`` (N m), rows 3-4 the stance-foot reaction (N).
        d_q, d_dq, d_ddq: (5, 3) partial derivatives of ``tau`` in q (per rad), dq (per rad/s),
            ddq (per rad/s^2); ``d_ddq[:3]`` is M(q).
    """

    tau: np.ndarray
    d_q: np.ndarray
    d_dq: np.ndarray
    d_ddq: np.ndarray


class StanceDynamics:
    """Fast evaluation of eq. (1) terms on a :class:`~lcw.model.Walker`'s Pinocchio model (own workspace)."""

    def __init__(self, walker: Walker) -> None:
        self.walker = walker
        self._model = walker.model
        self._data = walker.model.createData()
        eye = np.eye(5)
        self._T = np.column_stack([walker.pinocchio_configuration(e[:3], (e[3], e[4])) for e in eye])
        self._T3 = self._T[:, :3].copy()
        self._Tt = self._T.T.copy()
        self._a = np.asarray(walker.unactuated_direction, dtype=float)
        # a^T (paper rows 0-2) of a Pinocchio generalized force f is (T3 a) . f; the paper's ddq3 direction
        # is T3 e3 in Pinocchio velocities.
        self._ta = self._T3 @ self._a
        self._t3 = self._T3[:, 2].copy()
        self._lower = np.tril_indices(self._model.nv, -1)

    def _symmetric(self, M: np.ndarray) -> np.ndarray:
        """Pinocchio fills the upper triangle of joint-space inertias; mirror it."""
        M = np.array(M)
        M[self._lower] = M.T[self._lower]
        return M

    @property
    def unactuated_direction(self) -> np.ndarray:
        """a with a^T S = 0 (a = (1, 1, 1))."""
        return self._a

    def rnea(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> np.ndarray:
        """The 5 rows (M ddq + N + G, F_x, F_y) at (q, dq, ddq), stance foot at the origin and at rest."""
        tau = pin.rnea(self._model, self._data, self._T3 @ q, self._T3 @ dq, self._T3 @ ddq)
        return self._T.T @ tau

    def derivatives(self, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray) -> InverseDynamics:
        """RNEA and its exact partial derivatives (Pinocchio computeRNEADerivatives)."""
        qp, vp, ap = self._T3 @ q, self._T3 @ dq, self._T3 @ ddq
        d_q, d_v, d_a = pin.computeRNEADerivatives(self._model, self._data, qp, vp, ap)
        tau = self._Tt @ self._data.tau  # computeRNEADerivatives also runs the RNEA itself
        Tt = self._Tt
        return InverseDynamics(
            tau, Tt @ d_q @ self._T3, Tt @ d_v @ self._T3, Tt @ self._symmetric(d_a) @ self._T3
        )

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """M(q) of eq. (1), 3x3 (kg m^2)."""
        M = self._symmetric(pin.crba(self._model, self._data, self._T3 @ q))
        return self._T3.T @ M @ self._T3

    def constrained_torso(
        self, q: np.ndarray, dq: np.ndarray, ddz2: np.ndarray, full: bool = False, residual: float = 0.0
    ) -> tuple[float, np.ndarray, np.ndarray, np.ndarray, InverseDynamics | None]:
        """ddq3 for prescribed leg accelerations, and the partials of the unactuated row at that ddq.

        Returns ``(ddq3, F_q, F_dq, F_ddq, full_derivatives)`` where ``F = a^T (M ddq + N + G)`` (which
        equals ``residual`` (N m) at the returned ddq3: 0 by default, else a disturbance torque on the
        unactuated row, :mod:`lcw.planning.prediction`) and ``F_q, F_dq, F_ddq`` are its (3,) partials in q,
        dq, ddq; with ``full=True`` also the :class:`InverseDynamics` of all 5 rows at that acceleration. For
        a posture where ``a^T M[:, 2] <= 0`` (torso folded beyond the hip line; never on a walking motion)
        ddq3 and the partials are NaN.
        """
        model, data, T3 = self._model, self._data, self._T3
        qp = T3 @ q
        vp = T3 @ dq
        ap = T3[:, :2] @ ddz2
        tau0 = pin.rnea(model, data, qp, vp, ap)
        tau1 = pin.rnea(model, data, qp, vp, ap + self._t3)
        f0 = float(self._ta @ tau0)
        slope = float(self._ta @ (tau1 - tau0))  # a^T M[:, 2] > 0 for any posture with the torso above
        if not (slope > 1e-12 and np.isfinite(f0)):  # the hip line: no finite torso acceleration
            nan3 = np.full(3, np.nan)
            return math.nan, nan3, nan3, nan3, None
        ddq3 = (residual - f0) / slope
        ap = ap + ddq3 * self._t3
        d_q, d_v, d_a = pin.computeRNEADerivatives(model, data, qp, vp, ap)
        d_a = self._symmetric(d_a)
        ta = self._ta
        F_q = (ta @ d_q) @ T3
        F_v = (ta @ d_v) @ T3
        F_a = (ta @ d_a) @ T3
        full_d = None
        if full:
            Tt = self._Tt
            full_d = InverseDynamics(Tt @ data.tau, Tt @ d_q @ T3, Tt @ d_v @ T3, Tt @ d_a @ T3)
        return ddq3, F_q, F_v, F_a, full_d

    def torso_acceleration(self, q: np.ndarray, dq: np.ndarray, ddz2: np.ndarray) -> float:
        """ddq3 (rad/s^2) for prescribed leg accelerations ddz2: the root of ``a^T (M ddq + N + G) = 0``.

        The combination is affine in ddq3 with slope ``a^T M[:, 2] > 0``.
        """
        qp = self._T3 @ q
        ddq = np.array([ddz2[0], ddz2[1], 0.0])
        f0 = float(self._ta @ pin.rnea(self._model, self._data, qp, self._T3 @ dq, self._T3 @ ddq))
        M = self._symmetric(pin.crba(self._model, self._data, qp))
        return -f0 / float(self._ta @ M @ self._t3)
