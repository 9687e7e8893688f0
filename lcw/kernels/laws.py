"""The closed-loop right-hand sides of the laws that the compiled integrator (:mod:`lcw.sim.dopri`) can take.

A law is given to the kernels as ``(Cm, L)``: the controller's point-mass model
(:attr:`lcw.model.point_mass.PointMassModel.args`) and the law's own numbers. Three laws exist:

- the RHC's leg tracking (:class:`lcw.planning.TrackingLaw`): a polynomial leg reference
  ``z2_ref(t) = sum_k C[:, k] s^k``, ``s = (t - t0) / eta``, continued after ``t0 + eta`` with the end
  acceleration faded to zero (:attr:`lcw.planning.TrackingSettings.end_fade`); computed torque (eq. 11 +
  eq. 1 on the controller's model) ``v = ddz_ref + Kd (dz_ref - dz2) + Kp (z_ref - z2)``,
  ``Q = h_c + M_c[:, :2] v``, ``ddq3 = -a.Q / a.M_c[:, 2]`` (a = (1, 1, 1)), ``u = (Q + M_c[:, 2]
  ddq3)[:2]``; with limits (:class:`lcw.planning.TrackingLimits`) the PD part d of v is scaled by the
  lambda of :meth:`lcw.planning.Tracker.feedback_scale`, and the torque applied is the contact-feasible torque
  nearest the command (:func:`lcw.kernels.contact.feasible_torque`) or, without the projection, the command
  saturated at u_max;
- the HZD baseline's output zeroing (:class:`lcw.baselines.hzd.HZDLaw`, Grizzle, Abba & Plestan 2001):
  outputs ``y = (q3 - q3_d, q1 + q2)``, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` on the controller's
  model with v from the Bhat-Bernstein finite-time stabilizer;
- the RHC's rescue (:class:`lcw.planning.virtual.PathLaw`): the same output zeroing for outputs on the
  orbit's path in the stance angle, ``y = (q3 - c(q1), q1 + q2 - s(q1))``, to a critically damped error.

Each law then drives the plant of eq. (1), ``M_p ddq = S u - h_p``
(:func:`lcw.kernels.point_mass.plant_rhs`). :func:`closed_loop_rhs` chooses the law by the type of L
(``numba.extending.overload``), so every kernel calling it is specialized (and cached) per law.
"""

from __future__ import annotations

import math

import numpy as np

from lcw.kernels import AVAILABLE, njit
from lcw.kernels.contact import contact_scale, feasible_torque
from lcw.kernels.point_mass import adjugate, angles, mass_bias, plant_rhs
from lcw.kernels.polynomial import reference_state


@njit(cache=True, error_model="numpy")
def _tracking_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001
    """Right-hand side of the closed loop at (t, x) under a :class:`TrackingLaw`: dx = (dq, ddq); out = (u1,
    u2) (N m), the stance reaction (F_x, F_y) (N) and the feedback scale lambda (1 without limits) (see the
    module doc). All in scalars: no arrays are allocated or passed on."""
    coef, t0, eta, kp, kd, fade, limited, u_max, mu, f_min, project = L
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(x[0], x[1], x[2])
    v0 = x[3]
    v1 = x[4]
    v2 = x[5]
    # the reference and its continuation after t0 + eta (lcw.kernels.polynomial)
    z0, z1, r0, r1, a0, a1 = reference_state(coef, t0, eta, fade, t)
    M00, M01, M02, M11, M12, M22, h0, h1, h2, hx, hy = mass_bias(
        Cm, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    lam = 1.0
    if not limited:
        # computed torque on the controller's model (lcw.planning.Tracker.solve)
        w0 = a0 + kd * (r0 - v0) + kp * (z0 - x[0])
        w1 = a1 + kd * (r1 - v1) + kp * (z1 - x[1])
        Q0 = h0 + M00 * w0 + M01 * w1
        Q1 = h1 + M01 * w0 + M11 * w1
        Q2 = h2 + M02 * w0 + M12 * w1
        ddq3 = -(Q0 + Q1 + Q2) / (M02 + M12 + M22)
        u0 = Q0 + M02 * ddq3
        u1 = Q1 + M12 * ddq3
    else:
        # the feedback scaled to the limits (lcw.planning.Tracker.affine, feedback_scale, torque): the PD part
        d0 = kd * (r0 - v0) + kp * (z0 - x[0])
        d1 = kd * (r1 - v1) + kp * (z1 - x[1])
        # ddq3 = k0 + k1 v0 + k2 v1 (the unactuated row a.(h + M ddq) = 0)
        sm = M02 + M12 + M22
        k0 = -(h0 + h1 + h2) / sm
        k1 = -(M00 + M01 + M02) / sm
        k2 = -(M01 + M11 + M12) / sm
        # u = u0 + U v (rows 0-1); (F_x, F_y) = f0 + Fv v (rows 3-4: M_e[3:, k] = G_k (cos q_k, -sin q_k))
        ex0 = Cm[6] * c0
        ex1 = Cm[7] * c1
        ex2 = Cm[8] * c2
        ey0 = -Cm[6] * s0
        ey1 = -Cm[7] * s1
        ey2 = -Cm[8] * s2
        p0 = h0 + M02 * k0
        U00 = M00 + M02 * k1
        U01 = M01 + M02 * k2
        p1 = h1 + M12 * k0
        U10 = M01 + M12 * k1
        U11 = M11 + M12 * k2
        fx0 = hx + ex2 * k0
        F00 = ex0 + ex2 * k1
        F01 = ex1 + ex2 * k2
        fy0 = hy + ey2 * k0
        F10 = ey0 + ey2 * k1
        F11 = ey1 + ey2 * k2
        # the rows g_i(v_ff) <= 0 and their change b_i . d along the feedback
        uf0 = p0 + (U00 * a0 + U01 * a1)
        uf1 = p1 + (U10 * a0 + U11 * a1)
        ffx = fx0 + (F00 * a0 + F01 * a1)
        ffy = fy0 + (F10 * a0 + F11 * a1)
        du0 = U00 * d0 + U01 * d1
        du1 = U10 * d0 + U11 * d1
        dfx = F00 * d0 + F01 * d1
        dfy = F10 * d0 + F11 * d1
        lam = contact_scale(lam, uf0, uf1, du0, du1, ffx, ffy, dfx, dfy, u_max, f_min, mu)
        w0 = a0 + lam * d0
        w1 = a1 + lam * d1
        u0 = p0 + (U00 * w0 + U01 * w1)
        u1 = p1 + (U10 * w0 + U11 * w1)
        if project:
            # the contact-feasible torque nearest the command (lcw.kernels.contact.feasible_torque), with the
            # reaction's change per torque A = Fv U^-1
            det = U00 * U11 - U01 * U10
            A00 = (F00 * U11 - F01 * U10) / det
            A01 = (F01 * U00 - F00 * U01) / det
            A10 = (F10 * U11 - F11 * U10) / det
            A11 = (F11 * U00 - F10 * U01) / det
            fcx = fx0 + (F00 * w0 + F01 * w1)
            fcy = fy0 + (F10 * w0 + F11 * w1)
            u0, u1 = feasible_torque(u0, u1, fcx, fcy, A00, A01, A10, A11, u_max, f_min, mu)
        else:
            # the actuators saturate at u_max (lcw.planning.Tracker.torque)
            u0 = min(max(u0, -u_max), u_max)
            u1 = min(max(u1, -u_max), u_max)
    # the plant: M ddq = S u - h
    plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out)
    out[4] = lam


@njit(cache=True, error_model="numpy", inline="always")
def _minv_s_h(a, b, cc, d, e, ff, h0, h1, h2):  # noqa: ANN001
    """M^-1 S (by columns: M^-1 (1, 0, -1), M^-1 (0, 1, -1)) and M^-1 h on the controller's model, by the
    adjugate of the symmetric 3x3 M = (a, b, cc; b, d, e; cc, e, ff): (X00, X10, X20, X01, X11, X21, m0, m1,
    m2)."""
    A00, A01, A02, A11, A12, A22, det = adjugate(a, b, cc, d, e, ff)
    X00 = (A00 - A02) / det
    X10 = (A01 - A12) / det
    X20 = (A02 - A22) / det
    X01 = (A01 - A02) / det
    X11 = (A11 - A12) / det
    X21 = (A12 - A22) / det
    m0 = (A00 * h0 + A01 * h1 + A02 * h2) / det
    m1 = (A01 * h0 + A11 * h1 + A12 * h2) / det
    m2 = (A02 * h0 + A12 * h1 + A22 * h2) / det
    return X00, X10, X20, X01, X11, X21, m0, m1, m2


@njit(cache=True, error_model="numpy", inline="always")
def _bhat_bernstein(y, dy, alpha, eps):  # noqa: ANN001
    """v(y, dy) of the Bhat-Bernstein finite-time stabilizer (:func:`lcw.baselines.hzd.bhat_bernstein`, the
    same operations): ``phi = y + sgn(x2)|x2|^(2-a)/(2-a)``,
    ``v = (-sgn(x2)|x2|^a - sgn(phi)|phi|^(a/(2-a))) / eps^2`` with x2 = eps dy."""
    x2 = eps * dy
    phi = y + math.copysign(abs(x2) ** (2.0 - alpha), x2) / (2.0 - alpha)
    psi = -math.copysign(abs(x2) ** alpha, x2) - math.copysign(abs(phi) ** (alpha / (2.0 - alpha)), phi)
    return psi / eps**2


@njit(cache=True, error_model="numpy")
def _hzd_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001
    """Right-hand side of the closed loop at (t, x) under an :class:`HZDLaw` (the output-zeroing controller
    of :class:`lcw.baselines.hzd.HZDController`, time-invariant): dx = (dq, ddq); out = (u1, u2) (N m), the
    stance reaction (F_x, F_y) (N), 1.0. On the controller's model Cm
    (:func:`lcw.kernels.point_mass.mass_bias`, ``h = N + G``): ``L_g L_f h = H M^-1 S``,
    ``L_f^2 h = -H M^-1 h`` with ``H = [[0, 0, 1], [1, 1, 0]]``, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` with v
    from the Bhat-Bernstein stabilizer per output, clipped to the torque limit if there is one; then the plant
    then the plant (:func:`lcw.kernels.point_mass.plant_rhs`)."""
    q3d, alpha, eps, limited, u_lim = L
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(x[0], x[1], x[2])
    v0 = x[3]
    v1 = x[4]
    v2 = x[5]
    # the outputs y = (q3 - q3d, q1 + q2), dy = H dq
    w0 = _bhat_bernstein(x[2] - q3d, v2, alpha, eps)
    w1 = _bhat_bernstein(x[0] + x[1], v0 + v1, alpha, eps)
    # M^-1 S and M^-1 h on the controller's model, by the adjugate of the symmetric 3x3 M
    a, b, cc, d, e, ff, h0, h1, h2, _hx, _hy = mass_bias(
        Cm, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    X00, X10, X20, X01, X11, X21, m0, m1, m2 = _minv_s_h(a, b, cc, d, e, ff, h0, h1, h2)
    # u = (L_g L_f h)^-1 (v - L_f^2 h), by Cramer's rule on the 2x2 decoupling matrix
    D00 = X20
    D01 = X21
    D10 = X00 + X10
    D11 = X01 + X11
    r0 = w0 + m2
    r1 = w1 + (m0 + m1)
    dg = D00 * D11 - D01 * D10
    u0 = (D11 * r0 - D01 * r1) / dg
    u1 = (D00 * r1 - D10 * r0) / dg
    if limited:
        u0 = min(max(u0, -u_lim), u_lim)
        u1 = min(max(u1, -u_lim), u_lim)
    plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out)
    out[4] = 1.0


@njit(cache=True, error_model="numpy", inline="always")
def _polyval(c, x):  # noqa: ANN001
    """The polynomial with ascending coefficients c at x, by Horner's scheme (as numpy's polyval takes it)."""
    p = 0.0
    for k in range(c.shape[0] - 1, -1, -1):
        p = p * x + c[k]
    return p


@njit(cache=True, error_model="numpy")
def _path_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001
    """Right-hand side of the closed loop at (t, x) under a :class:`PathLaw` (the rescue's virtual constraints
    on the orbit's path, :mod:`lcw.planning.virtual`; time-invariant): dx = (dq, ddq); out = (u1, u2) (N m),
    the stance reaction (F_x, F_y) (N), the feedback scale lambda (1 without contact limits). The path's six
    polynomials (s, c, s', c', s'', c'' in rows of ``coefficients``) are evaluated at ``off + scl q1``
    (numpy's domain map); with ``H = [[-c', 0, 1], [1 - s', 1, 0]]``, ``y = (q3 - c, q1 + q2 - s)`` and, on
    the controller's model, ``ddy = H M^-1 S u - H M^-1 h - (c'', s'') dq1^2``, the torque gives
    ``ddy = -w^2 y - 2 w dy`` (Cramer's rule on the 2x2 gain); with contact limits its feedback scaled to them
    and, with the projection, the contact-feasible torque nearest that command
    (:func:`lcw.kernels.contact.feasible_torque`); clipped to the torque limit if there is one; then the plant
    (:func:`lcw.kernels.point_mass.plant_rhs`)."""
    off, scl, w, limited, u_lim, contact, u_max, mu, f_min, project, coefficients = L
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = angles(x[0], x[1], x[2])
    v0 = x[3]
    v1 = x[4]
    v2 = x[5]
    phase = off + scl * x[0]
    sw = _polyval(coefficients[0], phase)
    to = _polyval(coefficients[1], phase)
    dsw = _polyval(coefficients[2], phase)
    dto = _polyval(coefficients[3], phase)
    ddsw = _polyval(coefficients[4], phase)
    ddto = _polyval(coefficients[5], phase)
    # the outputs, dy = H dq, and the curvature dH/dt dq = -(c'', s'') dq1^2
    y0 = x[2] - to
    y1 = x[0] + x[1] - sw
    h00 = -dto
    h10 = 1.0 - dsw
    dy0 = h00 * v0 + v2
    dy1 = h10 * v0 + v1
    k0 = -ddto * v0 * v0
    k1 = -ddsw * v0 * v0
    # M^-1 S and M^-1 h on the controller's model, by the adjugate of the symmetric 3x3 M
    a, b, cc, d, e, ff, h0, h1, h2, hx, hy = mass_bias(
        Cm, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    X00, X10, X20, X01, X11, X21, m0, m1, m2 = _minv_s_h(a, b, cc, d, e, ff, h0, h1, h2)
    # gain H M^-1 S, drift -H M^-1 h, and u = gain^-1 (-w^2 y - 2 w dy - curvature - drift)
    D00 = h00 * X00 + X20
    D01 = h00 * X01 + X21
    D10 = h10 * X00 + X10
    D11 = h10 * X01 + X11
    dg = D00 * D11 - D01 * D10
    lam = 1.0
    if not contact:
        r0 = -w * w * y0 - 2.0 * w * dy0 - k0 + (h00 * m0 + m2)
        r1 = -w * w * y1 - 2.0 * w * dy1 - k1 + (h10 * m0 + m1)
        u0 = (D11 * r0 - D01 * r1) / dg
        u1 = (D00 * r1 - D10 * r0) / dg
    else:
        # the part that keeps the outputs' rates (ddy = 0) and the feedback, scaled to the contact's limits
        # as the tracking's feedback (lcw.planning.virtual.PathLaw.torque): ddq = M^-1 S u - M^-1 h, and
        # (F_x, F_y) = (hx, hy) + sum_k G_k (cos q_k, -sin q_k) ddq_k on the controller's model
        f0 = -k0 + (h00 * m0 + m2)
        f1 = -k1 + (h10 * m0 + m1)
        b0 = -w * w * y0 - 2.0 * w * dy0
        b1 = -w * w * y1 - 2.0 * w * dy1
        uf0 = (D11 * f0 - D01 * f1) / dg
        uf1 = (D00 * f1 - D10 * f0) / dg
        du0 = (D11 * b0 - D01 * b1) / dg
        du1 = (D00 * b1 - D10 * b0) / dg
        ex0 = Cm[6] * c0
        ex1 = Cm[7] * c1
        ex2 = Cm[8] * c2
        ey0 = -Cm[6] * s0
        ey1 = -Cm[7] * s1
        ey2 = -Cm[8] * s2
        gx0 = ex0 * X00 + ex1 * X10 + ex2 * X20
        gx1 = ex0 * X01 + ex1 * X11 + ex2 * X21
        gy0 = ey0 * X00 + ey1 * X10 + ey2 * X20
        gy1 = ey0 * X01 + ey1 * X11 + ey2 * X21
        ffx = hx - (ex0 * m0 + ex1 * m1 + ex2 * m2) + gx0 * uf0 + gx1 * uf1
        ffy = hy - (ey0 * m0 + ey1 * m1 + ey2 * m2) + gy0 * uf0 + gy1 * uf1
        dfx = gx0 * du0 + gx1 * du1
        dfy = gy0 * du0 + gy1 * du1
        lam = contact_scale(lam, uf0, uf1, du0, du1, ffx, ffy, dfx, dfy, u_max, f_min, mu)
        u0 = uf0 + lam * du0
        u1 = uf1 + lam * du1
        if project:
            # the contact-feasible torque nearest the command (lcw.kernels.contact.feasible_torque)
            fcx = ffx + lam * dfx
            fcy = ffy + lam * dfy
            u0, u1 = feasible_torque(u0, u1, fcx, fcy, gx0, gx1, gy0, gy1, u_max, f_min, mu)
    if limited:
        u0 = min(max(u0, -u_lim), u_lim)
        u1 = min(max(u1, -u_lim), u_lim)
    plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out)
    out[4] = lam


def closed_loop_rhs(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN201
    """The closed-loop right-hand side at (t, x) for the law L (:meth:`TrackingLaw.kernel_args`,
    :meth:`HZDLaw.kernel_args` or :meth:`PathLaw.kernel_args`): :func:`_tracking_loop` if L starts with the
    reference's coefficient array (11 entries), :func:`_path_loop` if it ends with the path's coefficients
    (11 entries), else :func:`_hzd_loop`. Compiled, the choice is made on L's type
    (``numba.extending.overload``), so every kernel calling this is specialized (and cached) per law."""
    if isinstance(L[0], np.ndarray):
        _tracking_loop(P, Cm, L, t, x, dx, out)
    elif isinstance(L[-1], np.ndarray):
        _path_loop(P, Cm, L, t, x, dx, out)
    else:
        _hzd_loop(P, Cm, L, t, x, dx, out)


if AVAILABLE:
    from numba import types
    from numba.extending import overload

    # Numba's stubs know neither the "cache" jit option of an overload nor the types of a BaseTuple (which
    # every tuple type has)
    @overload(closed_loop_rhs, jit_options={"cache": True, "error_model": "numpy"})  # type: ignore[typeddict-unknown-key]
    def _closed_loop_typed(P, Cm, L, t, x, dx, out):  # noqa: ANN001
        if isinstance(L, types.BaseTuple) and isinstance(L.types[0], types.Array):  # type: ignore[attr-defined]

            def tracking(P, Cm, L, t, x, dx, out):  # noqa: ANN001
                _tracking_loop(P, Cm, L, t, x, dx, out)

            return tracking

        if isinstance(L, types.BaseTuple) and isinstance(L.types[-1], types.Array):  # type: ignore[attr-defined]

            def path(P, Cm, L, t, x, dx, out):  # noqa: ANN001
                _path_loop(P, Cm, L, t, x, dx, out)

            return path

        def hzd(P, Cm, L, t, x, dx, out):  # noqa: ANN001
            _hzd_loop(P, Cm, L, t, x, dx, out)

        return hzd


@njit(cache=True, error_model="numpy")
def closed_loop(P, Cm, L, t, x):  # noqa: ANN001, ANN201
    """(dx (6,), u (2,) N m, (F_x, F_y) (2,) N) of the closed loop at (t, x) (for tests and checks)."""
    ws = np.zeros(5)
    dx = np.empty(6)
    closed_loop_rhs(P, Cm, L, t, x, dx, ws)
    return dx, ws[:2].copy(), ws[2:4].copy()


@njit(cache=True, error_model="numpy")
def feedback_scale(P, Cm, L, t, x):  # noqa: ANN001, ANN201
    """The feedback scale lambda in [0, 1] of the closed loop at (t, x) (1 without limits; for tests)."""
    ws = np.zeros(5)
    dx = np.empty(6)
    closed_loop_rhs(P, Cm, L, t, x, dx, ws)
    return ws[4]
