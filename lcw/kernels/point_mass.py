"""The walker's point-mass dynamics, compiled: the one implementation the compiled prediction and the compiled
integrator share.

The model (paper coordinates, :mod:`lcw.model`): point masses ``m_i`` at positions
``p_i = p_f + sum_k L[i, k] e(q_k)`` with ``e(q) = (sin q, cos q)`` and ``p_f`` the stance foot; for the
three-link walker the rows of ``L`` are the stance-leg mass (r/2, 0, 0), the hip (r, 0, 0), the swing-leg
mass (r, -r/2, 0) and the torso (r, 0, l) (:func:`lcw.model.point_mass.three_link`). With
``e'(q) = (cos q, -sin q)`` the acceleration of a mass with the stance foot at rest is
``a_i = sum_k L[i, k] (e'(q_k) ddq_k - e(q_k) dq_k^2)`` and the inverse dynamics of the extended model
(eq. 3 with ``ddx_f = ddy_f = 0``) are, by d'Alembert::

    (M ddq + N + G)_k = sum_i m_i L[i, k] e'(q_k) . (a_i + g e_y)        k = 1..3   (N m)
    (F_x, F_y)        = sum_i m_i (a_i + g e_y)                                       (N)

the second line being the stance-foot reaction (the lambda of eq. 2).

The reference implementation of everything here is Pinocchio on the URDF (:mod:`lcw.model.dynamics`,
:meth:`lcw.model.Walker.impact`); :func:`lcw.model.point_mass.point_mass_model` checks the two against
each other on every walker before a compiled path is used, and the tests compare every output.
"""

from __future__ import annotations

import math

import numpy as np

from lcw.kernels import njit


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
    rows(mass, lever, g, sc, dq, ddq, tau, d_q, d_dq, d_ddq, derivatives)


@njit(cache=True)
def rows(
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
def unactuated_row(
    mass: np.ndarray, lever: np.ndarray, g: float, sc: np.ndarray, dq: np.ndarray, ddq: np.ndarray
) -> tuple[float, float]:
    """The unactuated row ``a^T (M ddq + N + G)`` (a = (1, 1, 1)) at (ddq1, ddq2, 0) and its slope
    ``a^T M[:, 2]`` in ddq3 (the row is affine in ddq3); the same sums as :func:`rows`."""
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
def unactuated_partials(
    mass: np.ndarray, lever: np.ndarray, g: float, sc: np.ndarray, dq: np.ndarray, ddq: np.ndarray,
    F: np.ndarray,
) -> None:  # fmt: skip
    """Partials of the unactuated row ``F = a^T (M ddq + N + G)`` (a = (1, 1, 1)) in q, dq, ddq (3 each):
    the sums over rows 0-2 of :func:`rows`'s derivatives, without the other rows. With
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


# ------------------------------------------------------------ the same rows in scalars, for the integrator
@njit(cache=True, error_model="numpy", inline="always")
def angles(x):  # noqa: ANN001, ANN201
    """(s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12) of the state x: s_k, c_k = sin q_k, cos q_k and
    c_kj, s_kj = cos(q_k - q_j), sin(q_k - q_j) by the difference formulas (the arguments of :func:`rows`)."""
    s0 = math.sin(x[0])
    s1 = math.sin(x[1])
    s2 = math.sin(x[2])
    c0 = math.cos(x[0])
    c1 = math.cos(x[1])
    c2 = math.cos(x[2])
    return (
        s0, s1, s2, c0, c1, c2,
        c0 * c1 + s0 * s1, s0 * c1 - c0 * s1, c0 * c2 + s0 * s2, s0 * c2 - c0 * s2, c1 * c2 + s1 * s2,
        s1 * c2 - c1 * s2,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def adjugate(a, b, cc, d, e, ff):  # noqa: ANN001, ANN201
    """The upper triangle (A00, A01, A02, A11, A12, A22) of the adjugate of the symmetric 3x3 matrix with upper
    triangle (a, b, cc, d, e, ff), and its determinant: ``M^-1 = A / det``."""
    A00 = d * ff - e * e
    A01 = cc * e - b * ff
    A02 = b * e - cc * d
    return A00, A01, A02, a * ff - cc * cc, b * cc - a * e, a * d - b * b, a * A00 + b * A01 + cc * A02


@njit(cache=True, error_model="numpy", inline="always")
def scalar_rows(P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2):  # noqa: ANN001, ANN201
    """The rows (M ddq + N + G, F_x, F_y) of the point-mass inverse dynamics (eqs. 1-2, stance foot at rest)
    of the model P (:func:`model_args`) as ``h + M ddq``: returns the upper triangle of M(q)
    (M00, M01, M02, M11, M12, M22) and h = N + G (h0, h1, h2) and the reaction at ddq = 0 (hx, hy).
    s_k, c_k: sin q_k, cos q_k; c_kj, s_kj: cos(q_k - q_j), sin(q_k - q_j); v_k = dq_k.

    With ``W = L^T diag(m) L`` and ``G = L^T m`` the d'Alembert sums of :mod:`lcw.compiled` reduce to
    ``M_kj = W_kj cos(q_k - q_j)``, ``h_k = sum_j W_kj sin(q_k - q_j) dq_j^2 - g G_k sin q_k`` and
    ``F = sum_k G_k (e'(q_k) ddq_k - e(q_k) dq_k^2) + mtot g e_y`` (e = (sin, cos), e' = (cos, -sin)); the
    reaction's ddq part is added by the caller."""
    W00, W01, W02, W11, W12, W22, G0, G1, G2, mtot, g = P
    a0 = v0 * v0
    a1 = v1 * v1
    a2 = v2 * v2
    h0 = W01 * s01 * a1 + W02 * s02 * a2 - g * G0 * s0
    h1 = -W01 * s01 * a0 + W12 * s12 * a2 - g * G1 * s1
    h2 = -W02 * s02 * a0 - W12 * s12 * a1 - g * G2 * s2
    hx = -(G0 * s0 * a0 + G1 * s1 * a1 + G2 * s2 * a2)
    hy = mtot * g - (G0 * c0 * a0 + G1 * c1 * a1 + G2 * c2 * a2)
    return W00, W01 * c01, W02 * c02, W11, W12 * c12, W22, h0, h1, h2, hx, hy


@njit(cache=True, error_model="numpy", inline="always")
def plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out):  # noqa: ANN001, ANN201
    """The plant's part of a closed-loop right-hand side (of :func:`_tracking_loop` and :func:`_hzd_loop`):
    ``M_p ddq = S u - h_p`` (eq. 1) by the adjugate, dx = (dq, ddq), out[:4] = (u1, u2,
    F_x, F_y) with the stance reaction ``F = h_F + M_F ddq`` (eq. 2)."""
    a, b, cc, d, e, ff, h0, h1, h2, hx, hy = scalar_rows(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    b0 = u0 - h0
    b1 = u1 - h1
    b2 = -u0 - u1 - h2
    A00, A01, A02, A11, A12, A22, det = adjugate(a, b, cc, d, e, ff)
    dd0 = (A00 * b0 + A01 * b1 + A02 * b2) / det
    dd1 = (A01 * b0 + A11 * b1 + A12 * b2) / det
    dd2 = (A02 * b0 + A12 * b1 + A22 * b2) / det
    G0 = P[6]
    G1 = P[7]
    G2 = P[8]
    out[0] = u0
    out[1] = u1
    out[2] = hx + G0 * c0 * dd0 + G1 * c1 * dd1 + G2 * c2 * dd2
    out[3] = hy - G0 * s0 * dd0 - G1 * s1 * dd1 - G2 * s2 * dd2
    dx[0] = v0
    dx[1] = v1
    dx[2] = v2
    dx[3] = dd0
    dx[4] = dd1
    dx[5] = dd2

