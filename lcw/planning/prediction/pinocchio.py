"""The reference backend of the torso prediction: a Python RK4 loop over Pinocchio's RNEA and its derivatives
(:class:`lcw.model.dynamics.StanceDynamics`) and :meth:`lcw.model.Walker.impact`, for any walker."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from lcw.model.dynamics import StanceDynamics
from lcw.model.impact import RELABEL, ImpactResult
from lcw.model.walker import Walker
from lcw.planning.prediction.base import PredictorSettings, TorsoPredictor
from lcw.planning.reference import Reference


class _Grid:
    """The reference and its p-partials at the RK4 half-step points tau + j h / 2, j = 0..2 n_steps."""

    def __init__(self, ref: Reference, n_steps: int, n_p: int, n: int) -> None:
        self.t = ref.t0 + ref.eta * np.arange(2 * n_steps + 1) / (2 * n_steps)
        self.t[-1] = ref.t_end
        self.z, self.v, self.acc = ref.evaluate_many(self.t)
        shape = (len(self.t), 2, n)
        self.Zp, self.Vp, self.Ap = np.zeros(shape), np.zeros(shape), np.zeros(shape)
        if n_p:
            Zp, Vp, Ap = ref.partials_many(self.t)
            self.Zp[:, :, :n_p], self.Vp[:, :, :n_p], self.Ap[:, :, :n_p] = Zp, Vp, Ap


class PinocchioPredictor(TorsoPredictor):
    """psi and psi+ of eqs. (18)-(19) on a walker's Pinocchio model (own workspace)."""

    backend = "pinocchio"

    def __init__(self, walker: Walker, settings: PredictorSettings | None = None) -> None:
        super().__init__(settings)
        self.walker = walker
        self.dynamics = StanceDynamics(walker)

    def _stage(
        self,
        g: _Grid,
        j: int,
        x: np.ndarray,
        S: np.ndarray,
        want_sample: bool,
        delta: float = 0.0,
        delta_col: int = -1,
    ) -> tuple:
        """Right-hand side of the torso ODE and of its sensitivities at half-grid point j, with the
        unactuated row equal to ``delta`` (N m); column ``delta_col`` of S (-1: none) is delta's direction."""
        z, v, acc = g.z[j], g.v[j], g.acc[j]
        Zp, Vp, Ap = g.Zp[j], g.Vp[j], g.Ap[j]
        q = np.array([z[0], z[1], x[0]])
        dq = np.array([v[0], v[1], x[1]])
        ddq3, Fq, Fv, Fa, D = self.dynamics.constrained_torso(q, dq, acc, full=want_sample, residual=delta)
        if D is None and want_sample:  # degenerate posture: the caller sees NaN and stops as a fall
            want_sample = False
        dddq3 = -(Fq[:2] @ Zp + Fq[2] * S[0] + Fv[:2] @ Vp + Fv[2] * S[1] + Fa[:2] @ Ap) / Fa[2]
        if delta_col >= 0:  # F = delta: d(ddq3)/d(delta) = 1 / (dF/dddq3)
            dddq3[delta_col] += 1.0 / Fa[2]
        dx = np.array([x[1], ddq3])
        dS = np.vstack([S[1], dddq3])
        sample = None
        if want_sample and D is not None:
            Qd = np.vstack([Zp, S[0]])
            Vd = np.vstack([Vp, S[1]])
            Ad = np.vstack([Ap, dddq3])
            dtau = D.d_q @ Qd + D.d_dq @ Vd + D.d_ddq @ Ad
            ddq = np.array([acc[0], acc[1], ddq3])
            sample = (j, q, dq, ddq, D.tau, dtau, Zp, Vp)
        return dx, dS, sample

    def _integrate(
        self,
        g: _Grid,
        x: np.ndarray,
        S: np.ndarray,
        h: float,
        n_steps: int,
        per_sample: int,
        include_start: bool,
        delta: float = 0.0,
        delta_col: int = -1,
    ) -> tuple:
        """The reference implementation of :func:`lcw.planning.prediction.compiled.predict_torso` (same
        outputs)."""
        samples = []
        fell = False
        for i in range(n_steps):
            j = 2 * i
            # constraint samples every per_sample nodes; with include_start also every node of the first
            # interval (the torque transient right after an impact, where the acceleration is free)
            want = (i % per_sample == 0 and i > 0) or (include_start and i < per_sample)
            k1x, k1S, smp = self._stage(g, j, x, S, want, delta, delta_col)
            if smp is not None:
                samples.append(smp)
            k2x, k2S, _ = self._stage(g, j + 1, x + 0.5 * h * k1x, S + 0.5 * h * k1S, False, delta, delta_col)
            k3x, k3S, _ = self._stage(g, j + 1, x + 0.5 * h * k2x, S + 0.5 * h * k2S, False, delta, delta_col)
            k4x, k4S, _ = self._stage(g, j + 2, x + h * k3x, S + h * k3S, False, delta, delta_col)
            x = x + (h / 6.0) * (k1x + 2.0 * k2x + 2.0 * k3x + k4x)
            S = S + (h / 6.0) * (k1S + 2.0 * k2S + 2.0 * k3S + k4S)
            if not (np.all(np.isfinite(x)) and abs(x[0]) < self.settings.fall_angle):
                fell = True
                break
        if not fell:
            samples.append(self._stage(g, 2 * n_steps, x, S, True, delta, delta_col)[2])
        cols: list[Sequence] = list(zip(*samples, strict=True)) if samples else [[]] * 8
        node = np.array(cols[0], dtype=int)
        return (x, S, fell, len(samples), node) + tuple(np.array(c) for c in cols[1:])

    def _run(
        self,
        reference: Reference,
        x: np.ndarray,
        S: np.ndarray,
        n_p: int,
        include_start: bool,
        delta: float,
        delta_col: int,
        steps: tuple[int, int] | None = None,
    ) -> tuple:
        n_steps, per_sample = self.steps_for(reference.eta) if steps is None else steps
        g = _Grid(reference, n_steps, n_p, S.shape[1])
        return self._integrate(
            g, x, S, reference.eta / n_steps, n_steps, per_sample, include_start, delta, delta_col
        )

    def impact(self, q: np.ndarray, dq: np.ndarray) -> ImpactResult:
        """The impact map of eqs. (7)-(10) at a pre-impact state (:meth:`lcw.model.Walker.impact`)."""
        return self.walker.impact(q, dq)

    def impact_jacobian(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """d(q+, dq+)/d(q-, dq-) of eqs. (7)-(10), (6, 6): q+ = R q- exactly, the dq+ rows by central
        differences of the impact map."""
        e = self.settings.impact_fd_step
        J = np.zeros((6, 6))
        J[:3, :3] = RELABEL
        x0 = np.concatenate([q, dq])
        for j in range(6):
            xp, xm = x0.copy(), x0.copy()
            xp[j] += e
            xm[j] -= e
            fp = self.walker.impact(xp[:3], xp[3:]).dq_plus
            fm = self.walker.impact(xm[:3], xm[3:]).dq_plus
            J[3:, j] = (fp - fm) / (2.0 * e)
        return J
