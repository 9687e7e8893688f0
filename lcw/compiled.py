"""Compiled (Numba) fast path of the prediction: point-mass dynamics, the torso RK4 loop, the impact map.

The reference implementation of everything here is Pinocchio on the URDF (:mod:`lcw.stance_dynamics`,
:meth:`lcw.model.Walker.impact`, the Python loop of :meth:`lcw.prediction.Predictor.predict`). A decision
of the RHC integrates the torso ODE with its sensitivities over some hundred RK4 stages; from Python each
stage costs tens of microseconds of call overhead, far more than the arithmetic of a three-link robot.
This module does the same arithmetic in one compiled call. It is selected by
:class:`lcw.prediction.PredictorSettings` (``backend="auto"``) only after :func:`point_mass_model`
has checked it against Pinocchio on the walker at hand, and the tests compare every output with the
Pinocchio path.

The model (paper coordinates, :mod:`lcw.model`): point masses ``m_i`` at positions
``p_i = p_f + sum_k L[i, k] e(q_k)`` with ``e(q) = (sin q, cos q)`` and ``p_f`` the stance foot; for the
three-link walker the rows of ``L`` are the stance-leg mass (r/2, 0, 0), the hip (r, 0, 0), the swing-leg
mass (r, -r/2, 0) and the torso (r, 0, l). With ``e'(q) = (cos q, -sin q)`` the acceleration of a mass
with the stance foot at rest is ``a_i = sum_k L[i, k] (e'(q_k) ddq_k - e(q_k) dq_k^2)`` and the inverse
dynamics of the extended model (eq. 3 with ``ddx_f = ddy_f = 0``) are, by d'Alembert::

    (M ddq + N + G)_k = sum_i m_i L[i, k] e'(q_k) . (a_i + g e_y)        k = 1..3   (N m)
    (F_x, F_y)        = sum_i m_i (a_i + g e_y)                                       (N)

the second line being the stance-foot reaction (the lambda of eq. 2). Their partial derivatives in q, dq,
ddq follow by differentiating e and e' (:func:`inverse_dynamics`).
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from lcw.model import Walker
from lcw.stance_dynamics import StanceDynamics

try:  # Numba is a dependency of lcw; without it the Pinocchio path is used (lcw.prediction)
    from numba import njit

    AVAILABLE = True
except ImportError:  # pragma: no cover - exercised only on installs without numba
    AVAILABLE = False

    def njit(*args, **kwargs):  # noqa: ANN201, ANN002, ANN003 - stand-in decorator
        def wrap(f):  # noqa: ANN001, ANN202
            return f

        return wrap if not args or not callable(args[0]) else args[0]


@dataclass(frozen=True)
class PointMassModel:
    """The walker as point masses, the input of the compiled kernels.

    Attributes:
        mass: (n,) the point masses (kg).
        lever: (n, 3) L[i, k]: the mass i sits at ``p_f + sum_k L[i, k] (sin q_k, cos q_k)`` (m).
        swing_foot: (3,) the swing foot sits at ``p_f + sum_k swing_foot[k] (sin q_k, cos q_k)`` (m).
        g: gravity along -y (m/s^2).
    """

    mass: np.ndarray
    lever: np.ndarray
    swing_foot: np.ndarray
    g: float


def three_link(m: float, MH: float, MT: float, r: float, l: float, g: float) -> PointMassModel:
    """The point-mass layout of the three-link walker (:mod:`lcw.model`): legs r (m) with m (kg) at
    mid-leg, hip MH (kg), torso MT (kg) at l (m) above the hip."""
    mass = np.array([m, MH, m, MT], dtype=float)
    lever = np.array([[r / 2, 0.0, 0.0], [r, 0.0, 0.0], [r, -r / 2, 0.0], [r, 0.0, l]])
    return PointMassModel(mass, lever, np.array([r, -r, 0.0]), float(g))


COMPILED_TOLERANCE = 1e-8
"""Largest disagreement (N m, N, N s and their derivatives, relative to 1 + |value|) between the compiled
point-mass model and Pinocchio on the walker at the check states for the compiled path to be used."""


# ---------------------------------------------------------------------------------------- kernels
@njit(cache=True)
def inverse_dynamics(
    mass: np.ndarray, lever: np.ndarray, g: float, q: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
    tau: np.ndarray, d_q: np.ndarray, d_dq: np.ndarray, d_ddq: np.ndarray, derivatives: bool, sc: np.ndarray,
) -> None:  # fmt: skip
    """Rows (M ddq + N + G, F_x, F_y) of eqs. (1)-(2) into ``tau`` (5,); with ``derivatives`` also their
    partials in q, dq, ddq into ``d_q``, ``d_dq``, ``d_ddq`` (5, 3) (``d_ddq[:3]`` is M(q)). ``sc`` is a
    (2, 3) scratch array (it receives sin q, cos q)."""
    for k in range(3):
        sc[0, k] = math.sin(q[k])
        sc[1, k] = math.cos(q[k])
    _rows(mass, lever, g, sc, dq, ddq, tau, d_q, d_dq, d_ddq, derivatives)


@njit(cache=True)
def _rows(
    mass: np.ndarray, lever: np.ndarray, g: float, sc: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
    tau: np.ndarray, d_q: np.ndarray, d_dq: np.ndarray, d_ddq: np.ndarray, derivatives: bool,
) -> None:  # fmt: skip
    """:func:`inverse_dynamics` with sin q, cos q given (rows of ``sc``)."""
    s = sc[0]
    c = sc[1]
    tau[:] = 0.0
    if derivatives:
        d_q[:, :] = 0.0
        d_dq[:, :] = 0.0
        d_ddq[:, :] = 0.0
    for i in range(mass.shape[0]):
        mi = mass[i]
        wx = 0.0
        wy = g
        for k in range(3):
            Lk = lever[i, k]
            wx += Lk * (c[k] * ddq[k] - s[k] * dq[k] * dq[k])
            wy += Lk * (-s[k] * ddq[k] - c[k] * dq[k] * dq[k])
        for k in range(3):
            Lk = lever[i, k]
            if Lk != 0.0:
                tau[k] += mi * Lk * (c[k] * wx - s[k] * wy)
        tau[3] += mi * wx
        tau[4] += mi * wy
        if not derivatives:
            continue
        for j in range(3):
            Lj = lever[i, j]
            if Lj == 0.0:
                continue
            # partials of a_i in q_j, dq_j, ddq_j
            aqx = Lj * (-s[j] * ddq[j] - c[j] * dq[j] * dq[j])
            aqy = Lj * (-c[j] * ddq[j] + s[j] * dq[j] * dq[j])
            avx = -2.0 * Lj * s[j] * dq[j]
            avy = -2.0 * Lj * c[j] * dq[j]
            aax = Lj * c[j]
            aay = -Lj * s[j]
            for k in range(3):
                Lk = lever[i, k]
                if Lk == 0.0:
                    continue
                f = mi * Lk
                d_q[k, j] += f * (c[k] * aqx - s[k] * aqy)
                d_dq[k, j] += f * (c[k] * avx - s[k] * avy)
                d_ddq[k, j] += f * (c[k] * aax - s[k] * aay)
            d_q[3, j] += mi * aqx
            d_q[4, j] += mi * aqy
            d_dq[3, j] += mi * avx
            d_dq[4, j] += mi * avy
            d_ddq[3, j] += mi * aax
            d_ddq[4, j] += mi * aay
        for k in range(3):  # the projection e'(q_k) itself depends on q_k: d e'/dq = -e
            Lk = lever[i, k]
            if Lk != 0.0:
                d_q[k, k] += mi * Lk * (-s[k] * wx - c[k] * wy)


@njit(cache=True)
def _unactuated_row(
    mass: np.ndarray, lever: np.ndarray, g: float, sc: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> tuple[float, float]:
    """The unactuated row ``a^T (M ddq + N + G)`` (a = (1, 1, 1)) at (ddq1, ddq2, 0) and its slope
    ``a^T M[:, 2]`` in ddq3 (the row is affine in ddq3); the same sums as :func:`_rows`."""
    s = sc[0]
    c = sc[1]
    f0 = 0.0
    slope = 0.0
    for i in range(mass.shape[0]):
        wx = 0.0
        wy = g
        for k in range(2):
            Lk = lever[i, k]
            wx += Lk * (c[k] * ddq[k] - s[k] * dq[k] * dq[k])
            wy += Lk * (-s[k] * ddq[k] - c[k] * dq[k] * dq[k])
        L2 = lever[i, 2]
        wx -= L2 * s[2] * dq[2] * dq[2]
        wy -= L2 * c[2] * dq[2] * dq[2]
        for k in range(3):
            Lk = lever[i, k]
            if Lk != 0.0:
                f0 += mass[i] * Lk * (c[k] * wx - s[k] * wy)
                slope += mass[i] * Lk * L2 * (c[k] * c[2] + s[k] * s[2])
    return f0, slope


@njit(cache=True)
def _unactuated_partials(
    mass: np.ndarray, lever: np.ndarray, g: float, sc: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
    F: np.ndarray,
) -> None:  # fmt: skip
    """Partials of the unactuated row ``F = a^T (M ddq + N + G)`` (a = (1, 1, 1)) in q, dq, ddq (3 each):
    the sums over rows 0-2 of :func:`_rows`'s derivatives, without the other rows. With
    ``P_i = sum_k L[i, k] e'(q_k)``, F = sum_i m_i P_i . w_i and
    ``dF/dq_j = sum_i m_i (P_i . da_i/dq_j - L[i, j] e(q_j) . w_i)``, ``dF/ddq_j = sum_i m_i P_i . da_i/ddq_j``,
    ``dF/dddq_j = sum_i m_i L[i, j] P_i . e'(q_j)``; into the rows of F (3, 3): q, dq, ddq."""
    s = sc[0]
    c = sc[1]
    F[:, :] = 0.0
    for i in range(mass.shape[0]):
        mi = mass[i]
        wx = 0.0
        wy = g
        Px = 0.0
        Py = 0.0
        for k in range(3):
            Lk = lever[i, k]
            wx += Lk * (c[k] * ddq[k] - s[k] * dq[k] * dq[k])
            wy += Lk * (-s[k] * ddq[k] - c[k] * dq[k] * dq[k])
            Px += Lk * c[k]
            Py -= Lk * s[k]
        for j in range(3):
            Lj = lever[i, j]
            if Lj == 0.0:
                continue
            aqx = Lj * (-s[j] * ddq[j] - c[j] * dq[j] * dq[j])
            aqy = Lj * (-c[j] * ddq[j] + s[j] * dq[j] * dq[j])
            F[0, j] += mi * (Px * aqx + Py * aqy - Lj * (s[j] * wx + c[j] * wy))
            F[1, j] += mi * (-2.0 * Lj * dq[j]) * (Px * s[j] + Py * c[j])
            F[2, j] += mi * Lj * (Px * c[j] - Py * s[j])


@njit(cache=True)
def _stage(mass, lever, g, z, v, acc, Zp, Vp, Ap, x, S, want, w, dS, delta, delta_col):  # noqa: ANN001, ANN201
    """Torso ODE and its sensitivity ODE at one grid node (the compiled twin of ``Predictor._stage``).

    The unactuated row is ``a^T (M ddq + N + G) = delta`` (N m; 0: eq. 16 as written); column
    ``delta_col`` of S (-1: none) is the direction of delta, d(ddq3)/d(delta) = 1 / (a^T M[:, 2]).

    ``w`` is a workspace tuple (q, dq, ddq, tau, d_q, d_dq, d_ddq, dtau, sin/cos, F partials); returns (dq3, ddq3), writes the
    sensitivity rates into ``dS`` (2, n) and, if ``want``, leaves the planned (q, dq, ddq), the 5 rows and
    their derivatives along the n directions (dtau) in ``w``. A posture with the torso folded beyond the
    hip line (no finite torso acceleration) gives NaN."""
    q, dq, ddq, tau, Dq, Dv, Da, dtau, sc, F = w
    n = S.shape[1]
    q[0] = z[0]
    q[1] = z[1]
    q[2] = x[0]
    dq[0] = v[0]
    dq[1] = v[1]
    dq[2] = x[1]
    ddq[0] = acc[0]
    ddq[1] = acc[1]
    ddq[2] = 0.0
    for k in range(3):
        sc[0, k] = math.sin(q[k])
        sc[1, k] = math.cos(q[k])
    f0, slope = _unactuated_row(mass, lever, g, sc, dq, ddq)
    if not (slope > 1e-12 and math.isfinite(f0)):
        dS[:, :] = np.nan
        return np.nan, np.nan
    ddq3 = (delta - f0) / slope
    ddq[2] = ddq3
    _unactuated_partials(mass, lever, g, sc, dq, ddq, F)
    Fq0, Fq1, Fq2 = F[0, 0], F[0, 1], F[0, 2]
    Fv0, Fv1, Fv2 = F[1, 0], F[1, 1], F[1, 2]
    Fa0, Fa1, Fa2 = F[2, 0], F[2, 1], F[2, 2]
    if want:
        _rows(mass, lever, g, sc, dq, ddq, tau, Dq, Dv, Da, True)
    for d in range(n):
        dS[0, d] = S[1, d]
        dS[1, d] = -(
            Fq0 * Zp[0, d] + Fq1 * Zp[1, d] + Fq2 * S[0, d]
            + Fv0 * Vp[0, d] + Fv1 * Vp[1, d] + Fv2 * S[1, d]
            + Fa0 * Ap[0, d] + Fa1 * Ap[1, d]
        ) / Fa2  # fmt: skip
    if delta_col >= 0:
        dS[1, delta_col] += 1.0 / Fa2
    if want:
        for r in range(5):
            for d in range(n):
                dtau[r, d] = (
                    Dq[r, 0] * Zp[0, d] + Dq[r, 1] * Zp[1, d] + Dq[r, 2] * S[0, d]
                    + Dv[r, 0] * Vp[0, d] + Dv[r, 1] * Vp[1, d] + Dv[r, 2] * S[1, d]
                    + Da[r, 0] * Ap[0, d] + Da[r, 1] * Ap[1, d] + Da[r, 2] * dS[1, d]
                )  # fmt: skip
    return x[1], ddq3


@njit(cache=True)
def _reference_at(
    coeffs: np.ndarray, basis: np.ndarray, eta: float, s: float, z: np.ndarray, v: np.ndarray,
    acc: np.ndarray, Zp: np.ndarray, Vp: np.ndarray, Ap: np.ndarray,
) -> None:  # fmt: skip
    """The leg reference of :class:`lcw.reference.Reference` at normalized time s in [0, 1]: (z2, dz2,
    ddz2) into z, v, acc (rad, rad/s, rad/s^2) and their partials in p (the first ``basis.shape[2]``
    columns of Zp, Vp, Ap; the other columns stay zero)."""
    n_p = basis.shape[2]
    K = coeffs.shape[1]
    for leg in range(2):
        z[leg] = 0.0
        v[leg] = 0.0
        acc[leg] = 0.0
        for d in range(n_p):
            Zp[leg, d] = 0.0
            Vp[leg, d] = 0.0
            Ap[leg, d] = 0.0
    sk = 1.0  # s^k
    sk1 = 0.0  # k s^(k-1)
    sk2 = 0.0  # k (k-1) s^(k-2)
    prev1 = 0.0  # s^(k-1)
    prev2 = 0.0  # s^(k-2)
    for k in range(K):
        if k > 0:
            prev2 = prev1
            prev1 = sk
            sk = sk * s
        sk1 = k * prev1
        sk2 = k * (k - 1) * prev2
        d1 = sk1 / eta
        d2 = sk2 / (eta * eta)
        for leg in range(2):
            c = coeffs[leg, k]
            z[leg] += c * sk
            v[leg] += c * d1
            acc[leg] += c * d2
            for d in range(n_p):
                b = basis[leg, k, d]
                Zp[leg, d] += b * sk
                Vp[leg, d] += b * d1
                Ap[leg, d] += b * d2


@njit(cache=True)
def predict_torso(
    mass: np.ndarray, lever: np.ndarray, g: float, coeffs: np.ndarray, basis: np.ndarray, eta: float,
    x0: np.ndarray, S0: np.ndarray, n_steps: int, per_sample: int, include_start: bool, fall_angle: float,
    delta: float = 0.0, delta_col: int = -1,
) -> tuple:  # fmt: skip
    """Classical RK4 of the torso ODE and its forward sensitivities on the half-step grid (the compiled
    twin of :meth:`lcw.prediction.Predictor._integrate`: same nodes, same samples).

    The leg reference is the polynomial ``coeffs @ s^k`` (2, K) in ``s = (t - tau) / eta`` with partials
    ``basis`` (2, K, n_p) in p (:class:`lcw.reference.Reference`); grid node j is at s = j / (2 n_steps),
    RK4 step h = eta / n_steps. S0 (2, n), n >= n_p, is the initial sensitivity of (q3, dq3) (its columns
    after n_p: directions that do not move the reference). ``delta`` (N m) is a constant disturbance torque
    on the unactuated row, ``a^T (M ddq + N + G) = delta``; column ``delta_col`` of S (-1: none) is its
    direction (S0's column there should be 0).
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
    w = (np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(5), np.zeros((5, 3)), np.zeros((5, 3)),
         np.zeros((5, 3)), np.zeros((5, n)), np.zeros((2, 3)), np.zeros((3, 3)))  # fmt: skip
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
    _reference_at(coeffs, basis, eta, 0.0, Rz[0], Rv[0], Ra[0], RZp[0], RVp[0], RAp[0])
    count = 0
    fell = False
    for i in range(n_steps + 1):
        j = 2 * i
        want = i == n_steps or (i % per_sample == 0 and i > 0) or (include_start and i < per_sample)
        if i < n_steps:
            _reference_at(coeffs, basis, eta, (j + 1) / last, Rz[middle], Rv[middle], Ra[middle], RZp[middle],
                          RVp[middle], RAp[middle])  # fmt: skip
            s_end = 1.0 if j + 2 == last else (j + 2) / last
            _reference_at(coeffs, basis, eta, s_end, Rz[end], Rv[end], Ra[end], RZp[end], RVp[end], RAp[end])
        for st in range(4 if i < n_steps else 1):  # classical RK4: nodes start, middle, middle, end
            r = start if st == 0 else (middle if st < 3 else end)
            f = 0.0 if st == 0 else (0.5 * h if st < 3 else h)
            xs[0] = x[0] + f * kq[st - 1] if st else x[0]
            xs[1] = x[1] + f * kv[st - 1] if st else x[1]
            for a in range(2):
                for d in range(n):
                    Ss[a, d] = S[a, d] + f * kS[st - 1, a, d] if st else S[a, d]
            kq[st], kv[st] = _stage(
                mass,
                lever,
                g,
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
    return (x, S, fell, count, node[:count], sq[:count], sdq[:count], sddq[:count], stau[:count],
            sdtau[:count], sZp[:count], sVp[:count])  # fmt: skip


@njit(cache=True)
def _extended_mass_matrix(mass, lever, q):  # noqa: ANN001, ANN201
    """M_e of eq. (3), (5, 5), order (q1, q2, q3, x_f, y_f): sum of m_i J_i^T J_i."""
    s = np.sin(q)
    c = np.cos(q)
    Me = np.zeros((5, 5))
    J = np.zeros((2, 5))
    for i in range(mass.shape[0]):
        for k in range(3):
            J[0, k] = lever[i, k] * c[k]
            J[1, k] = -lever[i, k] * s[k]
        J[0, 3] = 1.0
        J[1, 3] = 0.0
        J[0, 4] = 0.0
        J[1, 4] = 1.0
        for a in range(5):
            for b in range(5):
                Me[a, b] += mass[i] * (J[0, a] * J[0, b] + J[1, a] * J[1, b])
    return Me


@njit(cache=True)
def _cholesky_solve(A, B):  # noqa: ANN001, ANN201
    """X with A X = B for a symmetric positive-definite A (Cholesky, no pivoting)."""
    n = A.shape[0]
    Lc = np.zeros((n, n))
    for i in range(n):
        for j in range(i + 1):
            acc = A[i, j]
            for k in range(j):
                acc -= Lc[i, k] * Lc[j, k]
            if i == j:
                Lc[i, i] = math.sqrt(acc) if acc > 0.0 else np.nan
            else:
                Lc[i, j] = acc / Lc[j, j]
    X = B.copy()
    m = X.shape[1]
    for col in range(m):
        for i in range(n):
            acc = X[i, col]
            for k in range(i):
                acc -= Lc[i, k] * X[k, col]
            X[i, col] = acc / Lc[i, i]
        for i in range(n - 1, -1, -1):
            acc = X[i, col]
            for k in range(i + 1, n):
                acc -= Lc[k, i] * X[k, col]
            X[i, col] = acc / Lc[i, i]
    return X


@njit(cache=True)
def impact(mass, lever, swing_foot, q, dq):  # noqa: ANN001, ANN201
    """Eq. (7) with the swing-foot Jacobian J_2: ``(dqe+ (5,), impulse (2,))`` before relabeling (the
    compiled twin of :meth:`lcw.model.Walker.impact` / :func:`lcw.impact.constrained_impact`)."""
    Me = _extended_mass_matrix(mass, lever, q)
    JT = np.zeros((5, 2))
    for k in range(3):
        JT[k, 0] = swing_foot[k] * math.cos(q[k])
        JT[k, 1] = -swing_foot[k] * math.sin(q[k])
    JT[3, 0] = 1.0
    JT[4, 1] = 1.0
    MinvJT = _cholesky_solve(Me, JT)
    D = JT.T @ MinvJT  # delassus, 2x2
    jv = np.zeros(2)
    for k in range(3):
        jv[0] += JT[k, 0] * dq[k]
        jv[1] += JT[k, 1] * dq[k]
    det = D[0, 0] * D[1, 1] - D[0, 1] * D[1, 0]
    lam = np.empty(2)
    lam[0] = -(D[1, 1] * jv[0] - D[0, 1] * jv[1]) / det
    lam[1] = -(-D[1, 0] * jv[0] + D[0, 0] * jv[1]) / det
    dqe = MinvJT @ lam
    for k in range(3):
        dqe[k] += dq[k]
    return dqe, lam


@njit(cache=True)
def impact_jacobian(mass, lever, swing_foot, q, dq, step):  # noqa: ANN001, ANN201
    """d(q+, dq+)/d(q-, dq-) of eqs. (7)-(10), (6, 6): q+ = R q- exactly, the dq+ rows by central
    differences of :func:`impact` with ``step`` (the twin of ``Predictor.impact_jacobian``)."""
    J = np.zeros((6, 6))
    J[0, 1] = 1.0
    J[1, 0] = 1.0
    J[2, 2] = 1.0
    x0 = np.empty(6)
    x0[:3] = q
    x0[3:] = dq
    for j in range(6):
        xp = x0.copy()
        xm = x0.copy()
        xp[j] += step
        xm[j] -= step
        fp, _ = impact(mass, lever, swing_foot, xp[:3], xp[3:])
        fm, _ = impact(mass, lever, swing_foot, xm[:3], xm[3:])
        # relabel (eq. 8): dq+ = (dq2, dq1, dq3) of the unrelabeled solution
        J[3, j] = (fp[1] - fm[1]) / (2.0 * step)
        J[4, j] = (fp[0] - fm[0]) / (2.0 * step)
        J[5, j] = (fp[2] - fm[2]) / (2.0 * step)
    return J


_CHECKED: dict[int, tuple[weakref.ref, tuple[PointMassModel | None, str]]] = {}
"""compiled_model's verdicts by walker (id -> (weak reference, verdict)); a Walker is never changed."""


def compiled_model(walker: Walker, states: int = 4, seed: int = 0) -> tuple[PointMassModel | None, str]:
    """The walker's point-mass model for :mod:`lcw.compiled`, if it reproduces Pinocchio on this walker.

    Compares the compiled inverse dynamics (5 rows and their partials in q, dq, ddq) and impact map
    (eq. 7) with :class:`~lcw.stance_dynamics.StanceDynamics` and :meth:`~lcw.model.Walker.impact` at
    ``states`` pseudo-random states (angles within 1 rad, rates within 3 rad/s, accelerations within
    30 rad/s^2). Returns ``(model, "")`` if the largest disagreement relative to ``1 + |value|`` is at most
    :data:`COMPILED_TOLERANCE`, else ``(None, reason)``.

    The check (1-2.5 ms) runs once per walker object and check (states, seed): every simulation, predictor
    and controller on the same walker reuses its verdict.
    """
    if not AVAILABLE:
        return None, "numba is not installed"
    key = id(walker)
    hit = _CHECKED.get(key)
    if hit is not None and hit[0]() is walker and (states, seed) == (4, 0):
        return hit[1]
    verdict = _check_point_mass(walker, states, seed)
    if (states, seed) == (4, 0):
        _CHECKED[key] = (weakref.ref(walker, lambda _ref, key=key: _CHECKED.pop(key, None)), verdict)
    return verdict


def _check_point_mass(walker: Walker, states: int, seed: int) -> tuple[PointMassModel | None, str]:
    """The comparison of :func:`compiled_model`, uncached."""
    p = walker.params
    pm = three_link(p.m, p.MH, p.MT, p.r, p.l, p.g)
    dyn = StanceDynamics(walker)
    rng = np.random.default_rng(seed)
    worst = 0.0
    tau, d_q, d_v, d_a = np.zeros(5), np.zeros((5, 3)), np.zeros((5, 3)), np.zeros((5, 3))
    sc = np.zeros((2, 3))
    for _ in range(states):
        q, dq, ddq = rng.uniform(-1, 1, 3), rng.uniform(-3, 3, 3), rng.uniform(-30, 30, 3)
        ref = dyn.derivatives(q, dq, ddq)
        inverse_dynamics(pm.mass, pm.lever, pm.g, q, dq, ddq, tau, d_q, d_v, d_a, True, sc)
        imp = walker.impact(q, dq)
        dqe, lam = impact(pm.mass, pm.lever, pm.swing_foot, q, dq)
        for mine, theirs in (
            (tau, ref.tau), (d_q, ref.d_q), (d_v, ref.d_dq), (d_a, ref.d_ddq), (dqe, imp.dqe_plus), (lam, imp.impulse)
        ):  # fmt: skip
            worst = max(worst, float(np.max(np.abs(mine - theirs) / (1.0 + np.abs(theirs)))))
    if not worst <= COMPILED_TOLERANCE:
        return None, (
            f"the point-mass model of {walker.urdf_path} differs from Pinocchio by {worst:.2e} (relative) "
            f"> {COMPILED_TOLERANCE:.0e}: the URDF is not the point-mass walker (rotational inertia?)"
        )
    return pm, ""
