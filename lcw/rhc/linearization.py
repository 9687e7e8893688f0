"""psi+ (eq. 19) linearized on the designed orbit: what the first guesses (:mod:`lcw.rhc.guesses`), the
look-ahead term (:class:`lcw.rhc.LookAhead`) and the rescue's path (:class:`lcw.rhc.PathRescue`) refer to.

:class:`OrbitLinearization` predicts the p = 0 reference from the designed orbit's post-impact state on the
controller's own model and linearizes psi+ in p, in the start state and in the disturbance delta, each
computed once, on first use.
"""

from __future__ import annotations

import numpy as np

from lcw.gait import Gait
from lcw.planning.prediction import TorsoPredictor
from lcw.planning.reference import Reference, ReferenceFamily


class OrbitLinearization:
    """psi+ (eq. 19) of the p = 0 reference from the designed orbit's post-impact state, linearized in p, in
    the start state and in the disturbance (each computed once, on first use)."""

    def __init__(self, gait: Gait, family: ReferenceFamily, predictor: TorsoPredictor) -> None:
        self.gait = gait
        self.family = family
        self.predictor = predictor
        self.target = np.asarray(gait.torso_post, dtype=float)
        self._torso: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._full: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None
        self._delta: np.ndarray | None = None

    def _base(self, start_directions: bool = False) -> Reference:
        g = self.gait
        return self.family.build(
            0.0,
            g.step_time,
            g.q_plus[:2],
            g.dq_plus[:2],
            None,
            g.z2_final,
            g.dz2_final,
            start_directions=start_directions,
        )

    def torso(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(J_p, J_x, du): d psi+/dp, d psi+/d(q3, dq3) and the torque sensitivities at the samples."""
        if self._torso is None:
            pred = self.predictor.predict(
                self._base(), self.target, initial_sensitivity=True, include_start=True
            )
            n = self.family.dimension
            self._torso = (pred.d_torso_plus[:, :n], pred.d_torso_plus[:, n:], pred.sample_du[:, :, :n])
        return self._torso

    def full_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(J_p, J_s, J_x, du): also d psi+/d(z2, dz2) of the start state of the p = 0 reference (its exact
        start directions, :meth:`lcw.planning.ReferenceFamily.build`)."""
        if self._full is None:
            pred = self.predictor.predict(
                self._base(start_directions=True), self.target, initial_sensitivity=True, include_start=True
            )
            n = self.family.dimension
            D = pred.d_torso_plus
            self._full = (D[:, :n], D[:, n : n + 4], D[:, n + 4 :], pred.sample_du[:, :, :n])
        return self._full

    def path_samples(self) -> tuple[np.ndarray, np.ndarray]:
        """(q, dq) ((k, 3) rad, rad/s) of the orbit at the prediction's samples of the p = 0 reference, in
        time order from the post-impact state to the pre-impact one, for its path
        (:class:`lcw.planning.virtual.OrbitPath`)."""
        g = self.gait
        pred = self.predictor.predict(self._base(), self.target, sensitivity=False)
        q = np.vstack([g.q_plus, pred.sample_q, pred.q_minus])
        dq = np.vstack([g.dq_plus, pred.sample_dq, pred.dq_minus])
        keep = np.concatenate([[True], np.diff(q[:, 0]) > 0.0])  # the last sample may be at the impact
        return q[keep], dq[keep]

    def disturbance(self) -> np.ndarray:
        """d psi+/d(delta) (rad/(N m), rad/(s N m))."""
        if self._delta is None:
            pred = self.predictor.predict(
                self._base(), self.target, sensitivity=False, include_start=True, disturbance_sensitivity=True
            )
            self._delta = pred.d_torso_plus[:, 0].copy()
        return self._delta
