"""The compiled backend of the torso prediction: the RK4 loop of eq. (18) with its forward sensitivities and
the constraint samples in one Numba call, on the walker's point masses (:mod:`lcw.kernels.point_mass`).

It is the same arithmetic as the Pinocchio backend (:mod:`lcw.planning.prediction.pinocchio`): the same grid
nodes, stages and samples; the tests compare every field of the two predictions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from lcw.errors import ControllerError
from lcw.kernels import njit
from lcw.kernels.point_mass import impact, impact_jacobian, rows, unactuated, unactuated_partials
from lcw.kernels.polynomial import reference_at
from lcw.model.impact import RELABEL, ImpactResult
from lcw.model.point_mass import PointMassModel
from lcw.planning.prediction.base import PredictorSettings, TorsoPredictor
from lcw.planning.reference import Reference


@njit(cache=True, inline="always")
def _torso_acceleration(P, z, v, acc, x, q, dq, delta):  # noqa: ANN001
    """ddq3 of the torso ODE (module doc of :mod:`lcw.planning.prediction.base`) with the legs at (z, v, acc)
    and the torso at x = (q3, dq3): ``(delta - f0) / slope`` of the unactuated row; NaN when the torso is
    folded beyond the hip line (slope <= 0) or the row is not finite. Writes the posture into q, dq (3,)."""
    q[0] = z[0]
    q[1] = z[1]
    q[2] = x[0]
    dq[0] = v[0]
    dq[1] = v[1]
    dq[2] = x[1]
    f0, slope = unactuated(P, q, dq, acc[0], acc[1])
    if not (slope > 1e-12 and math.isfinite(f0)):
        return np.nan
    return (delta - f0) / slope


@njit(cache=True)
def _stage(P, z, v, acc, Zp, Vp, Ap, x, S, want, w, dS, delta, delta_col):  # noqa: ANN001
    """Torso ODE and its sensitivity ODE at one grid node (the compiled twin of
    ``PinocchioPredictor._stage``).

    The unactuated row is ``a^T (M ddq + N + G) = delta`` (N m; 0: eq. 16 as written); column
    ``delta_col`` of S (-1: none) is the direction of delta, d(ddq3)/d(delta) = 1 / (a^T M[:, 2]).

    ``w`` is a workspace tuple (q, dq, ddq, tau, d_q, d_dq, d_ddq, dtau, sin/cos, F partials); returns
    (dq3, ddq3), writes the sensitivity rates into ``dS`` (2, n) and, if ``want``, leaves the planned
    (q, dq, ddq), the 5 rows and their derivatives along the n directions (dtau) in ``w``. A posture with the
    torso folded beyond the hip line (no finite torso acceleration) gives NaN."""
    q, dq, ddq, tau, Dq, Dv, Da, dtau, sc, F = w
    n = S.shape[1]
    ddq[0] = acc[0]
    ddq[1] = acc[1]
    ddq[2] = 0.0
    ddq3 = _torso_acceleration(P, z, v, acc, x, q, dq, delta)
    if math.isnan(ddq3):
        dS[:, :] = np.nan
        return np.nan, np.nan
    ddq[2] = ddq3
    unactuated_partials(P, q, dq, ddq, F, sc)
    Fq0, Fq1, Fq2 = F[0, 0], F[0, 1], F[0, 2]
    Fv0, Fv1, Fv2 = F[1, 0], F[1, 1], F[1, 2]
    Fa0, Fa1, Fa2 = F[2, 0], F[2, 1], F[2, 2]
    if want:
        rows(P, q, dq, ddq, tau, Dq, Dv, Da, True, sc)
    for d in range(n):
        dS[0, d] = S[1, d]
        dS[1, d] = (
            -(
                Fq0 * Zp[0, d]
                + Fq1 * Zp[1, d]
                + Fq2 * S[0, d]
                + Fv0 * Vp[0, d]
                + Fv1 * Vp[1, d]
                + Fv2 * S[1, d]
                + Fa0 * Ap[0, d]
                + Fa1 * Ap[1, d]
            )
            / Fa2
        )
    if delta_col >= 0:
        dS[1, delta_col] += 1.0 / Fa2
    if want:
        for r in range(5):
            for d in range(n):
                dtau[r, d] = (
                    Dq[r, 0] * Zp[0, d]
                    + Dq[r, 1] * Zp[1, d]
                    + Dq[r, 2] * S[0, d]
                    + Dv[r, 0] * Vp[0, d]
                    + Dv[r, 1] * Vp[1, d]
                    + Dv[r, 2] * S[1, d]
                    + Da[r, 0] * Ap[0, d]
                    + Da[r, 1] * Ap[1, d]
                    + Da[r, 2] * dS[1, d]
                )
    return x[1], ddq3


@njit(cache=True)
def predict_torso(
    P: tuple,
    coeffs: np.ndarray,
    basis: np.ndarray,
    eta: float,
    x0: np.ndarray,
    S0: np.ndarray,
    n_steps: int,
    per_sample: int,
    include_start: bool,
    fall_angle: float,
    delta: float = 0.0,
    delta_col: int = -1,
) -> tuple:
    """Classical RK4 of the torso ODE and its forward sensitivities on the half-step grid (the compiled
    twin of :meth:`lcw.planning.prediction.pinocchio.PinocchioPredictor._integrate`: same nodes, same
    samples).

    P is the point-mass model (:attr:`lcw.model.point_mass.PointMassModel.args`). The leg reference is the
    polynomial ``coeffs @ s^k`` (2, K) in ``s = (t - tau) / eta`` with partials ``basis`` (2, K, n_p) in p
    (:class:`lcw.planning.Reference`, :func:`lcw.kernels.polynomial.reference_at`); grid node j is at
    s = j / (2 n_steps), RK4 step h = eta / n_steps. S0 (2, n), n >= n_p, is the initial sensitivity of
    (q3, dq3) (its columns after n_p: directions that do not move the reference). ``delta`` (N m) is a
    constant disturbance torque on the unactuated row, ``a^T (M ddq + N + G) = delta``; column ``delta_col``
    of S (-1: none) is its direction (S0's column there should be 0).
    Returns ``(x, S, fell, count, node, q, dq, ddq, tau, dtau, dz2, dv2)``: the final (q3, dq3) and its
    (2, n) sensitivity, whether the torso passed ``fall_angle`` (rad) or the dynamics broke down, and the
    ``count`` constraint samples (grid node index, planned q, dq, ddq (3,), the 5 rows (N m, N), their
    (5, n) derivatives, and the (2, n) derivatives of the planned z2 and dz2).
    """
    n = S0.shape[1]
    h = eta / n_steps
    last = 2 * n_steps
    cap = n_steps + per_sample + 2
    node = np.zeros(cap, np.int64)
    sq = np.zeros((cap, 3))
    sdq = np.zeros((cap, 3))
    sddq = np.zeros((cap, 3))
    stau = np.zeros((cap, 5))
    sdtau = np.zeros((cap, 5, n))
    sZp = np.zeros((cap, 2, n))
    sVp = np.zeros((cap, 2, n))
    w = (
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(5),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((5, 3)),
        np.zeros((5, n)),
        np.zeros((2, 3)),
        np.zeros((3, 3)),
    )
    # the reference at three nodes: the step's start, middle and end (z, v, acc, Zp, Vp, Ap each)
    Rz, Rv, Ra = np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))
    RZp, RVp, RAp = np.zeros((3, 2, n)), np.zeros((3, 2, n)), np.zeros((3, 2, n))
    x = x0.copy()
    S = S0.copy()
    xs = np.empty(2)
    Ss = np.empty((2, n))
    kq = np.zeros(4)  # RK4 stage rates of q3, dq3 and of S
    kv = np.zeros(4)
    kS = np.zeros((4, 2, n))
    start, middle, end = 0, 1, 2  # rows of the R arrays holding the step's start, middle and end node
    reference_at(coeffs, basis, eta, 0.0, Rz[0], Rv[0], Ra[0], RZp[0], RVp[0], RAp[0])
    count = 0
    fell = False
    for i in range(n_steps + 1):
        j = 2 * i
        want = i == n_steps or (i % per_sample == 0 and i > 0) or (include_start and i < per_sample)
        if i < n_steps:
            reference_at(
                coeffs,
                basis,
                eta,
                (j + 1) / last,
                Rz[middle],
                Rv[middle],
                Ra[middle],
                RZp[middle],
                RVp[middle],
                RAp[middle],
            )
            s_end = 1.0 if j + 2 == last else (j + 2) / last
            reference_at(coeffs, basis, eta, s_end, Rz[end], Rv[end], Ra[end], RZp[end], RVp[end], RAp[end])
        for st in range(4 if i < n_steps else 1):  # classical RK4: nodes start, middle, middle, end
            r = start if st == 0 else (middle if st < 3 else end)
            f = 0.0 if st == 0 else (0.5 * h if st < 3 else h)
            xs[0] = x[0] + f * kq[st - 1] if st else x[0]
            xs[1] = x[1] + f * kv[st - 1] if st else x[1]
            for a in range(2):
                for d in range(n):
                    Ss[a, d] = S[a, d] + f * kS[st - 1, a, d] if st else S[a, d]
            kq[st], kv[st] = _stage(
                P,
                Rz[r],
                Rv[r],
                Ra[r],
                RZp[r],
                RVp[r],
                RAp[r],
                xs,
                Ss,
                want and st == 0,
                w,
                kS[st],
                delta,
                delta_col,
            )
            if want and st == 0:
                node[count] = j
                sq[count] = w[0]
                sdq[count] = w[1]
                sddq[count] = w[2]
                stau[count] = w[3]
                sdtau[count] = w[7]
                sZp[count] = RZp[start]
                sVp[count] = RVp[start]
                count += 1
        if i == n_steps:
            break
        x[0] = x[0] + (h / 6.0) * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3])
        x[1] = x[1] + (h / 6.0) * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3])
        for a in range(2):
            for d in range(n):
                S[a, d] = S[a, d] + (h / 6.0) * (
                    kS[0, a, d] + 2.0 * kS[1, a, d] + 2.0 * kS[2, a, d] + kS[3, a, d]
                )
        if not (math.isfinite(x[0]) and math.isfinite(x[1]) and abs(x[0]) < fall_angle):
            fell = True
            break
        start, end = end, start  # the end node is the next step's start
    return (
        x,
        S,
        fell,
        count,
        node[:count],
        sq[:count],
        sdq[:count],
        sddq[:count],
        stau[:count],
        sdtau[:count],
        sZp[:count],
        sVp[:count],
    )


@njit(cache=True)
def torso_states(models, coeffs, eta, x0, n_steps, fall_angle, delta):  # noqa: ANN001, ANN201
    """The torso state (q3, dq3) at the end of the reference ``coeffs`` (2, K) over eta (s) from x0, on each
    of several point-mass models at once (``models``: a tuple of
    :attr:`lcw.model.point_mass.PointMassModel.args`), by the RK4 of :func:`predict_torso` with ``n_steps``
    steps, without sensitivities or samples: the same nodes, stages and arithmetic, so each row is bit for bit
    the state :func:`predict_torso` gives on that model (its x). The reference is evaluated once per node for
    all the models. ``delta`` (N m): the disturbance torque on the unactuated row. Returns ``(x, fell)``:
    (m, 2) and (m,), fell as in :func:`predict_torso` (past ``fall_angle`` (rad), or the dynamics broke down;
    that row is then meaningless)."""
    m = len(models)
    h = eta / n_steps
    last = 2 * n_steps
    basis = np.zeros((2, coeffs.shape[1], 0))
    Rz, Rv, Ra = np.zeros((3, 2)), np.zeros((3, 2)), np.zeros((3, 2))
    none = np.zeros((2, 0))
    x = np.empty((m, 2))
    for k in range(m):
        x[k, 0] = x0[0]
        x[k, 1] = x0[1]
    fell = np.zeros(m, np.bool_)
    q, dq, xs = np.zeros(3), np.zeros(3), np.empty(2)
    kq, kv = np.zeros(4), np.zeros(4)
    start, middle, end = 0, 1, 2  # rows of the R arrays holding the step's start, middle and end node
    reference_at(coeffs, basis, eta, 0.0, Rz[0], Rv[0], Ra[0], none, none, none)
    for i in range(n_steps):
        j = 2 * i
        reference_at(coeffs, basis, eta, (j + 1) / last, Rz[middle], Rv[middle], Ra[middle], none, none, none)
        s_end = 1.0 if j + 2 == last else (j + 2) / last
        reference_at(coeffs, basis, eta, s_end, Rz[end], Rv[end], Ra[end], none, none, none)
        for k in range(m):
            if fell[k]:
                continue
            for st in range(4):  # classical RK4: nodes start, middle, middle, end
                r = start if st == 0 else (middle if st < 3 else end)
                f = 0.0 if st == 0 else (0.5 * h if st < 3 else h)
                xs[0] = x[k, 0] + f * kq[st - 1] if st else x[k, 0]
                xs[1] = x[k, 1] + f * kv[st - 1] if st else x[k, 1]
                kv[st] = _torso_acceleration(models[k], Rz[r], Rv[r], Ra[r], xs, q, dq, delta)
                kq[st] = np.nan if math.isnan(kv[st]) else xs[1]
            x[k, 0] = x[k, 0] + (h / 6.0) * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3])
            x[k, 1] = x[k, 1] + (h / 6.0) * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3])
            if not (math.isfinite(x[k, 0]) and math.isfinite(x[k, 1]) and abs(x[k, 0]) < fall_angle):
                fell[k] = True
        start, end = end, start  # the end node is the next step's start
    return x, fell


class CompiledPredictor(TorsoPredictor):
    """psi and psi+ of eqs. (18)-(19) on a point-mass model (:class:`lcw.model.point_mass.PointMassModel`).

    Attributes:
        model: the point-mass model the predictions use (the walker's, or one with an estimated torso mass:
            :meth:`with_model`).
    """

    backend = "compiled"

    @staticmethod
    def require(predictor: TorsoPredictor, owner: str) -> CompiledPredictor:
        """``predictor`` itself if it is compiled, else raise :class:`lcw.errors.ControllerError` (``owner``,
        the part that needs it, is named in the message)."""
        if not isinstance(predictor, CompiledPredictor):
            raise ControllerError(
                f"{owner} needs the compiled prediction backend, but the predictor uses "
                f"{predictor.backend!r}: {predictor.backend_reason}"
            )
        return predictor

    def __init__(self, model: PointMassModel, settings: PredictorSettings | None = None) -> None:
        super().__init__(settings)
        self.model = model

    def with_model(self, model: PointMassModel) -> CompiledPredictor:
        """A predictor like this one (same settings) on another point-mass model (e.g. another torso mass)."""
        return CompiledPredictor(model, self.settings)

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
        pm = self.model
        basis = np.ascontiguousarray(reference.basis[:, :, :n_p])
        return predict_torso(
            pm.args,
            reference.coefficients,
            basis,
            reference.eta,
            x,
            S,
            n_steps,
            per_sample,
            include_start,
            self.settings.fall_angle,
            delta,
            delta_col,
        )

    def torso_states_at(
        self,
        models: Sequence[PointMassModel],
        reference: Reference,
        torso: np.ndarray,
        t0: float,
        t1: float,
        disturbance: float = 0.0,
    ) -> list[np.ndarray | None]:
        """The torso state (q3, dq3) at t1 on each of ``models`` (the same settings as this predictor) in one
        compiled call (:func:`torso_states`): each is ``self.with_model(model).torso_at(reference, torso, t0,
        t1, disturbance)[0]`` bit for bit, without its derivative in delta; None where the torso falls on the
        way, all None if the interval is not inside the reference's (:meth:`torso_at`)."""
        interval = self._interval(reference, torso, t0, t1)
        if interval is None:
            return [None] * len(models)
        coeffs, eta, x, n = interval
        args = tuple(model.args for model in models)
        states, fell = torso_states(args, coeffs, eta, x, n, self.settings.fall_angle, float(disturbance))
        return [None if f else state for state, f in zip(states, fell.tolist(), strict=True)]

    def torso_state_at(
        self, reference: Reference, torso: np.ndarray, t0: float, t1: float, disturbance: float = 0.0
    ) -> np.ndarray | None:
        """:meth:`lcw.planning.TorsoPredictor.torso_state_at` by :meth:`torso_states_at` on this predictor's
        own model: the same state bit for bit, without integrating its derivative in delta."""
        return self.torso_states_at((self.model,), reference, torso, t0, t1, disturbance)[0]

    def impact(self, q: np.ndarray, dq: np.ndarray) -> ImpactResult:
        """The impact map of eqs. (7)-(10) at a pre-impact state (:func:`lcw.kernels.point_mass.impact`)."""
        pm = self.model
        dqe, lam = impact(pm.args, q, dq)
        return ImpactResult(
            q_minus=q.copy(),
            dq_minus=dq.copy(),
            q_plus=RELABEL @ q,
            dq_plus=RELABEL @ dqe[:3],
            dqe_plus=dqe,
            impulse=lam,
            trailing_foot_velocity=dqe[3:].copy(),
        )

    def impact_jacobian(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """d(q+, dq+)/d(q-, dq-) of eqs. (7)-(10), (6, 6), by central differences of the compiled impact."""
        pm = self.model
        return impact_jacobian(pm.args, q, dq, self.settings.impact_fd_step)
