"""The walker's point-mass dynamics, compiled: the one implementation that the compiled prediction and the
compiled integrator share.

The model (paper coordinates, :mod:`lcw.model`): point masses ``m_i`` at ``p_i = p_f + sum_k L[i, k] e(q_k)``
with ``e(q) = (sin q, cos q)`` and ``p_f`` the stance foot (:func:`lcw.model.point_mass.three_link`). With the
stance foot at rest, d'Alembert's principle reduces the extended model of eq. (3) to the matrices
``W = L^T diag(m) L`` (kg m^2) and ``G = L^T m`` (kg m) and the total mass::

    (M ddq + N + G)_k = sum_j W_kj cos(q_k - q_j) ddq_j + sum_j W_kj sin(q_k - q_j) dq_j^2
                        - G_k (g_c sin q_k + g_s cos q_k)
    F_x = sum_k G_k (cos q_k ddq_k - sin q_k dq_k^2) - m_tot g_s
    F_y = m_tot g_c - sum_k G_k (sin q_k ddq_k + cos q_k dq_k^2)

with gravity ``(g_s, -g_c) = (g sin gamma, -g cos gamma)`` in the frame of a ground inclined by gamma
(+ downhill; :attr:`lcw.model.Walker.slope`; level ground: g_s = 0, g_c = g), so that the gravity term is
``-g G_k sin(q_k + gamma)``;

the last two the stance-foot reaction (the lambda of eq. 2); the extended mass matrix of eq. (3) has
``M_e[:3, :3] = M``, ``M_e[3, k] = G_k cos q_k``, ``M_e[4, k] = -G_k sin q_k`` and ``m_tot`` on the foot's
diagonal. A model is passed to the kernels as the 15 numbers of
:attr:`lcw.model.point_mass.PointMassModel.args`: the upper triangle of W, G, m_tot, g_c, the swing foot's
levers (the swing foot sits at ``p_f + sum_k sf_k e(q_k)``) and g_s.

:func:`mass_bias` evaluates M and ``h = N + G`` in scalars (the closed-loop right-hand sides of
:mod:`lcw.kernels.laws` use it, allocation-free); :func:`rows` adds ddq and the exact partial derivatives in
q, dq, ddq (the prediction's sensitivities); :func:`impact` is eq. (7) on M_e and the swing foot's Jacobian.
The reference implementation is Pinocchio on the URDF (:mod:`lcw.model.dynamics`,
:meth:`lcw.model.Walker.impact`); :func:`lcw.model.point_mass.point_mass_model` checks the two against each
other on every walker before a compiled path is used, and the tests compare every output.
"""

from __future__ import annotations

import math

import numpy as np

from lcw.kernels import njit


@njit(cache=True, error_model="numpy", inline="always")
def angles(q0, q1, q2):  # noqa: ANN001, ANN201
    """(s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12): s_k, c_k = sin q_k, cos q_k and
    c_kj, s_kj = cos(q_k - q_j), sin(q_k - q_j) by the difference formulas."""
    s0 = math.sin(q0)
    s1 = math.sin(q1)
    s2 = math.sin(q2)
    c0 = math.cos(q0)
    c1 = math.cos(q1)
    c2 = math.cos(q2)
    return (
        s0,
        s1,
        s2,
        c0,
        c1,
        c2,
        c0 * c1 + s0 * s1,
        s0 * c1 - c0 * s1,
        c0 * c2 + s0 * s2,
        s0 * c2 - c0 * s2,
        c1 * c2 + s1 * s2,
        s1 * c2 - c1 * s2,
    )


@njit(cache=True, error_model="numpy", inline="always")
def mass_bias(P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2):  # noqa: ANN001, ANN201
    """M(q) (upper triangle M00, M01, M02, M11, M12, M22; kg m^2), h = N + G (h0, h1, h2; N m) and the stance
    reaction at ddq = 0 (hx, hy; N) of the model P (module doc), from the :func:`angles` of q and dq = v."""
    W00, W01, W02, W11, W12, W22, G0, G1, G2, mtot, gc = (
        P[0],
        P[1],
        P[2],
        P[3],
        P[4],
        P[5],
        P[6],
        P[7],
        P[8],
        P[9],
        P[10],
    )
    gs = P[14]
    a0 = v0 * v0
    a1 = v1 * v1
    a2 = v2 * v2
    h0 = W01 * s01 * a1 + W02 * s02 * a2 - G0 * (gc * s0 + gs * c0)
    h1 = -W01 * s01 * a0 + W12 * s12 * a2 - G1 * (gc * s1 + gs * c1)
    h2 = -W02 * s02 * a0 - W12 * s12 * a1 - G2 * (gc * s2 + gs * c2)
    hx = -(G0 * s0 * a0 + G1 * s1 * a1 + G2 * s2 * a2) - mtot * gs
    hy = mtot * gc - (G0 * c0 * a0 + G1 * c1 * a1 + G2 * c2 * a2)
    return W00, W01 * c01, W02 * c02, W11, W12 * c12, W22, h0, h1, h2, hx, hy


@njit(cache=True, error_model="numpy", inline="always")
def adjugate(a, b, cc, d, e, ff):  # noqa: ANN001, ANN201
    """The upper triangle (A00, A01, A02, A11, A12, A22) of the adjugate of the symmetric 3x3 matrix with
    upper triangle (a, b, cc, d, e, ff), and its determinant: ``M^-1 = A / det``."""
    A00 = d * ff - e * e
    A01 = cc * e - b * ff
    A02 = b * e - cc * d
    return A00, A01, A02, a * ff - cc * cc, b * cc - a * e, a * d - b * b, a * A00 + b * A01 + cc * A02


@njit(cache=True, error_model="numpy", inline="always")
def plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out):  # noqa: ANN001, ANN201
    """The plant of eq. (1) under the hip torques (u0, u1): ``M ddq = S u - h`` by the adjugate,
    dx = (dq, ddq), out[:4] = (u1, u2, F_x, F_y) with the stance reaction ``F = h_F + M_F ddq`` (eq. 2)."""
    a, b, cc, d, e, ff, h0, h1, h2, hx, hy = mass_bias(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    b0 = u0 - h0
    b1 = u1 - h1
    b2 = -u0 - u1 - h2
    A00, A01, A02, A11, A12, A22, det = adjugate(a, b, cc, d, e, ff)
    dd0 = (A00 * b0 + A01 * b1 + A02 * b2) / det
    dd1 = (A01 * b0 + A11 * b1 + A12 * b2) / det
    dd2 = (A02 * b0 + A12 * b1 + A22 * b2) / det
    out[0] = u0
    out[1] = u1
    out[2] = hx + P[6] * c0 * dd0 + P[7] * c1 * dd1 + P[8] * c2 * dd2
    out[3] = hy - P[6] * s0 * dd0 - P[7] * s1 * dd1 - P[8] * s2 * dd2
    dx[0] = v0
    dx[1] = v1
    dx[2] = v2
    dx[3] = dd0
    dx[4] = dd1
    dx[5] = dd2


@njit(cache=True, error_model="numpy", inline="always")
def _w(P, k, j):  # noqa: ANN001
    """W_kj from the upper triangle in P."""
    if k > j:
        k, j = j, k
    return P[k * (5 - k) // 2 + j]


@njit(cache=True, error_model="numpy")
def rows(P, q, dq, ddq, tau, d_q, d_dq, d_ddq, derivatives, sc):  # noqa: ANN001, ANN201
    """The rows (M ddq + N + G, F_x, F_y) of eqs. (1)-(2) at (q, dq, ddq) into ``tau`` (5,); with
    ``derivatives`` also their partials in q, dq, ddq into ``d_q``, ``d_dq``, ``d_ddq`` (5, 3) (``d_ddq[:3]``
    is M(q), ``d_ddq`` the first three columns of M_e). ``sc`` is a (2, 3) scratch array (it receives sin q,
    cos q)."""
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(q[0], q[1], q[2])
    M00, M01, M02, M11, M12, M22, h0, h1, h2, hx, hy = mass_bias(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, dq[0], dq[1], dq[2]
    )
    G0, G1, G2 = P[6], P[7], P[8]
    a0, a1, a2 = ddq[0], ddq[1], ddq[2]
    tau[0] = M00 * a0 + M01 * a1 + M02 * a2 + h0
    tau[1] = M01 * a0 + M11 * a1 + M12 * a2 + h1
    tau[2] = M02 * a0 + M12 * a1 + M22 * a2 + h2
    tau[3] = hx + G0 * c0 * a0 + G1 * c1 * a1 + G2 * c2 * a2
    tau[4] = hy - G0 * s0 * a0 - G1 * s1 * a1 - G2 * s2 * a2
    if not derivatives:
        return
    sc[0, 0], sc[0, 1], sc[0, 2] = s0, s1, s2
    sc[1, 0], sc[1, 1], sc[1, 2] = c0, c1, c2
    gc, gs = P[10], P[14]
    for k in range(3):
        sk, ck, Gk = sc[0, k], sc[1, k], P[6 + k]
        diag = -Gk * (gc * ck - gs * sk)
        for j in range(3):
            w = _w(P, k, j)
            sj, cj = sc[0, j], sc[1, j]
            ckj = ck * cj + sk * sj
            skj = sk * cj - ck * sj
            d_ddq[k, j] = w * ckj
            d_dq[k, j] = 2.0 * w * skj * dq[j]
            if j != k:
                vj2 = dq[j] * dq[j]
                d_q[k, j] = w * skj * ddq[j] - w * ckj * vj2
                diag += -w * skj * ddq[j] + w * ckj * vj2
            else:
                d_q[k, j] = 0.0
        d_q[k, k] = diag
        vk2 = dq[k] * dq[k]
        d_ddq[3, k] = Gk * ck
        d_ddq[4, k] = -Gk * sk
        d_dq[3, k] = -2.0 * Gk * sk * dq[k]
        d_dq[4, k] = -2.0 * Gk * ck * dq[k]
        d_q[3, k] = -Gk * (sk * ddq[k] + ck * vk2)
        d_q[4, k] = -Gk * (ck * ddq[k] - sk * vk2)


@njit(cache=True, error_model="numpy")
def unactuated(P, q, dq, a0, a1):  # noqa: ANN001, ANN201
    """The unactuated row ``a^T (M ddq + N + G)`` (a = (1, 1, 1)) at ddq = (a0, a1, 0) and its slope
    ``a^T M[:, 2]`` in ddq3 (the row is affine in ddq3)."""
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(q[0], q[1], q[2])
    M00, M01, M02, M11, M12, M22, h0, h1, h2, _hx, _hy = mass_bias(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, dq[0], dq[1], dq[2]
    )
    f0 = (M00 + M01 + M02) * a0 + (M01 + M11 + M12) * a1 + h0 + h1 + h2
    return f0, M02 + M12 + M22


@njit(cache=True, error_model="numpy")
def unactuated_partials(P, q, dq, ddq, F, sc):  # noqa: ANN001, ANN201
    """Partials of the unactuated row ``F = a^T (M ddq + N + G)`` (the sum of :func:`rows`' first three) in
    q, dq, ddq into the rows of F (3, 3)::

        dF/dddq_j = sum_k W_kj c_kj,   dF/ddq_j = 2 dq_j sum_k W_kj s_kj,
        dF/dq_j   = sum_(k != j) [W_kj s_kj (ddq_j + ddq_k) + W_kj c_kj (dq_k^2 - dq_j^2)]
                    - G_j (g_c cos q_j - g_s sin q_j)

    with c_kj, s_kj = cos, sin(q_k - q_j); ``sc`` is a (2, 3) scratch array."""
    for k in range(3):
        sc[0, k] = math.sin(q[k])
        sc[1, k] = math.cos(q[k])
    gc, gs = P[10], P[14]
    for j in range(3):
        sj, cj = sc[0, j], sc[1, j]
        fa = 0.0
        fv = 0.0
        fq = -P[6 + j] * (gc * cj - gs * sj)
        for k in range(3):
            w = _w(P, k, j)
            sk, ck = sc[0, k], sc[1, k]
            ckj = ck * cj + sk * sj
            skj = sk * cj - ck * sj
            fa += w * ckj
            fv += w * skj
            if k != j:
                fq += w * skj * (ddq[j] + ddq[k]) + w * ckj * (dq[k] * dq[k] - dq[j] * dq[j])
        F[0, j] = fq
        F[1, j] = 2.0 * dq[j] * fv
        F[2, j] = fa


@njit(cache=True, error_model="numpy")
def _cholesky_solve(A, B):  # noqa: ANN001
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


@njit(cache=True, error_model="numpy")
def impact(P, q, dq):  # noqa: ANN001, ANN201
    """Eq. (7) with M_e and the swing-foot Jacobian J_2: ``(dqe+ (5,), impulse (2,))`` before relabeling (the
    compiled twin of :meth:`lcw.model.Walker.impact` / :func:`lcw.model.impact.constrained_impact`)."""
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(q[0], q[1], q[2])
    M00, M01, M02, M11, M12, M22, _h0, _h1, _h2, _hx, _hy = mass_bias(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, 0.0, 0.0, 0.0
    )
    s = (s0, s1, s2)
    c = (c0, c1, c2)
    Me = np.zeros((5, 5))
    Me[0, 0], Me[0, 1], Me[0, 2], Me[1, 1], Me[1, 2], Me[2, 2] = M00, M01, M02, M11, M12, M22
    Me[1, 0], Me[2, 0], Me[2, 1] = M01, M02, M12
    JT = np.zeros((5, 2))
    for k in range(3):
        Me[3, k] = Me[k, 3] = P[6 + k] * c[k]
        Me[4, k] = Me[k, 4] = -P[6 + k] * s[k]
        JT[k, 0] = P[11 + k] * c[k]
        JT[k, 1] = -P[11 + k] * s[k]
    Me[3, 3] = Me[4, 4] = P[9]
    JT[3, 0] = 1.0
    JT[4, 1] = 1.0
    MinvJT = _cholesky_solve(Me, JT)
    D = JT.T @ MinvJT  # Delassus, 2x2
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


@njit(cache=True, error_model="numpy")
def impact_jacobian(P, q, dq, step):  # noqa: ANN001, ANN201
    """d(q+, dq+)/d(q-, dq-) of eqs. (7)-(10), (6, 6): q+ = R q- exactly, the dq+ rows by central differences
    of :func:`impact` with ``step``."""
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
        fp, _ = impact(P, xp[:3], xp[3:])
        fm, _ = impact(P, xm[:3], xm[3:])
        # relabel (eq. 8): dq+ = (dq2, dq1, dq3) of the unrelabeled solution
        J[3, j] = (fp[1] - fm[1]) / (2.0 * step)
        J[4, j] = (fp[0] - fm[0]) / (2.0 * step)
        J[5, j] = (fp[2] - fm[2]) / (2.0 * step)
    return J
