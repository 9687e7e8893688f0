"""The Dormand-Prince 5(4) pair of the compiled integrator (:mod:`lcw.sim.dopri`, whose doc describes the
method): the tableau, the stages, the error norm, the events and their location, the starting step, the
samples, and one segment of the closed loop (:func:`segment`); and fixed steps for the convergence test."""

from __future__ import annotations

import math
from fractions import Fraction as Fr

import numpy as np

from lcw.kernels import njit
from lcw.kernels.laws import closed_loop_rhs

# ------------------------------------------------------------------------------------------ the tableau
TABLEAU_C = (Fr(0), Fr(1, 5), Fr(3, 10), Fr(4, 5), Fr(8, 9), Fr(1), Fr(1))
"""Nodes c_i of the Dormand-Prince 5(4) pair (exact)."""
TABLEAU_A = (
    (),
    (Fr(1, 5),),
    (Fr(3, 40), Fr(9, 40)),
    (Fr(44, 45), Fr(-56, 15), Fr(32, 9)),
    (Fr(19372, 6561), Fr(-25360, 2187), Fr(64448, 6561), Fr(-212, 729)),
    (Fr(9017, 3168), Fr(-355, 33), Fr(46732, 5247), Fr(49, 176), Fr(-5103, 18656)),
    (Fr(35, 384), Fr(0), Fr(500, 1113), Fr(125, 192), Fr(-2187, 6784), Fr(11, 84)),
)
"""Rows a_ij (j < i) of the Dormand-Prince 5(4) pair (exact); the last row is the 5th-order weights (FSAL)."""
TABLEAU_B5 = (Fr(35, 384), Fr(0), Fr(500, 1113), Fr(125, 192), Fr(-2187, 6784), Fr(11, 84), Fr(0))
"""Weights of the 5th-order solution (propagated)."""
TABLEAU_B4 = (
    Fr(5179, 57600),
    Fr(0),
    Fr(7571, 16695),
    Fr(393, 640),
    Fr(-92097, 339200),
    Fr(187, 2100),
    Fr(1, 40),
)
"""Weights of the embedded 4th-order solution (error estimate)."""

_C = np.array([float(c) for c in TABLEAU_C])
_A = np.zeros((7, 7))
for _i, _row in enumerate(TABLEAU_A):
    for _j, _a in enumerate(_row):
        _A[_i, _j] = float(_a)
_B5 = np.array([float(b) for b in TABLEAU_B5])
_E = np.array([float(b5 - b4) for b5, b4 in zip(TABLEAU_B5, TABLEAU_B4, strict=True)])

SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
"""Step-size control: new step = old step * clip(SAFETY err^(-1/5), MIN_FACTOR, MAX_FACTOR)."""


@njit(cache=True, error_model="numpy")
def _stages(P, Cm, L, t, y, h, K, ytmp, y5, ws):  # noqa: ANN001
    """Stages 2..6 of one Dormand-Prince step of length h from (t, y), K[0] = f(t, y) given; y5 = the
    5th-order solution at t + h. Returns the number of right-hand side evaluations (5)."""
    for st in range(1, 6):
        for i in range(6):
            acc = 0.0
            for j in range(st):
                acc += _A[st, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        closed_loop_rhs(P, Cm, L, t + _C[st] * h, ytmp, K[st], ws)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += _B5[j] * K[j, i]
        y5[i] = y[i] + h * acc
    return 5


@njit(cache=True, error_model="numpy")
def _error_norm(K, h, y, y5, rtol, atol):  # noqa: ANN001
    """RMS of the embedded error estimate h sum (b5 - b4)_j k_j, scaled by atol + rtol max(|y|, |y5|)."""
    total = 0.0
    for i in range(6):
        e = 0.0
        for j in range(7):
            e += _E[j] * K[j, i]
        sc = atol + rtol * max(abs(y[i]), abs(y5[i]))
        total += (h * e / sc) ** 2
    return math.sqrt(total / 6.0)


@njit(cache=True, error_model="numpy")
def _event_values(y, r, min_hip, G, out):  # noqa: ANN001
    """The guard (impact: upward; G = (kind, angle, tolerance) of :meth:`lcw.sim.hybrid.Guard.kernel_args`:
    kind 0 q1 + q2, kind 1 the stance-angle surface of :class:`lcw.sim.hybrid.StanceAngle`), hip height
    r cos q1 - min_hip (fall: downward), cos q3 (torso below the hip: downward)."""
    if G[0] == 0.0:
        out[0] = y[0] + y[1]
    else:
        h = r * (math.cos(y[0]) - math.cos(y[1]))
        out[0] = max(min(y[0] - G[1], (G[2] - h) / r), (-G[2] - h) / r)
    out[1] = r * math.cos(y[0]) - min_hip
    out[2] = math.cos(y[2])


@njit(cache=True, error_model="numpy")
def _locate(P, Cm, L, t, y, y5, K, h, which, fa, fb, r, min_hip, G, Kp, ytmp, ye, ws, gv):  # noqa: ANN001
    """Length tau in [0, h] of the partial step from (t, y) (K[0] = f(t, y)) whose end state ye is on the
    zero of event ``which`` (fa, fb: its values at tau = 0 and at tau = h, where the state is y5; of opposite
    signs or zero), by the Illinois method. Returns (tau, right-hand side evaluations)."""
    if fa == 0.0:
        ye[:] = y
        return 0.0, 0
    if fb == 0.0:
        ye[:] = y5
        return h, 0
    n_eval = 0
    Kp[0, :] = K[0, :]
    a = 0.0
    b = h
    tol = 4.0 * 2.220446049250313e-16 * max(1.0, abs(t) + abs(h))
    side = 0
    tau = h
    for _ in range(200):
        tau = (a * fb - b * fa) / (fb - fa)
        if not (a < tau < b):
            tau = 0.5 * (a + b)
        n_eval += _stages(P, Cm, L, t, y, tau, Kp, ytmp, ye, ws)
        _event_values(ye, r, min_hip, G, gv)
        fc = gv[which]
        if fc == 0.0:
            break
        if (fc > 0.0) == (fb > 0.0):  # the root is in [a, tau]
            b = tau
            fb = fc
            if side == -1:
                fa *= 0.5
            side = -1
        else:  # in [tau, b]
            a = tau
            fa = fc
            if side == 1:
                fb *= 0.5
            side = 1
        if b - a <= tol:
            break
    return tau, n_eval


@njit(cache=True, error_model="numpy")
def _initial_step(P, Cm, L, t, y, f0, t_end, rtol, atol, ws):  # noqa: ANN001
    """Starting step (Hairer, Norsett & Wanner, sec. II.4) for a method of order 5 (error order 4)."""
    d0 = 0.0
    d1 = 0.0
    for i in range(6):
        sc = atol + rtol * abs(y[i])
        d0 += (y[i] / sc) ** 2
        d1 += (f0[i] / sc) ** 2
    d0 = math.sqrt(d0 / 6.0)
    d1 = math.sqrt(d1 / 6.0)
    h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
    h0 = min(h0, t_end - t)
    y1 = y + h0 * f0
    f1 = np.empty(6)
    closed_loop_rhs(P, Cm, L, t + h0, y1, f1, ws)
    d2 = 0.0
    for i in range(6):
        sc = atol + rtol * abs(y[i])
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / 6.0) / h0
    m = max(d1, d2)
    h1 = max(1e-6, 1e-3 * h0) if m <= 1e-15 else (0.01 / m) ** 0.2
    return min(100.0 * h0, h1, t_end - t)


@njit(cache=True, error_model="numpy")
def _put(ts, x, uf, T, X, U, F, n):  # noqa: ANN001
    """Sample n: time ts, state x, (u1, u2, F_x, F_y) = uf."""
    T[n] = ts
    X[n, :] = x
    U[n, 0] = uf[0]
    U[n, 1] = uf[1]
    F[n, 0] = uf[2]
    F[n, 1] = uf[3]
    return n + 1


@njit(cache=True, error_model="numpy")
def _store(P, Cm, L, ts, x, T, X, U, F, n, scratch, ws):  # noqa: ANN001
    """Sample n: time ts, state x, and the u, F of the closed loop there."""
    closed_loop_rhs(P, Cm, L, ts, x, scratch, ws)
    return _put(ts, x, ws, T, X, U, F, n)


@njit(cache=True, error_model="numpy")
def segment(  # noqa: ANN201
    P,  # noqa: ANN001
    Cm,  # noqa: ANN001
    L,  # noqa: ANN001
    t,  # noqa: ANN001
    t_end,  # noqa: ANN001
    y,  # noqa: ANN001
    h,  # noqa: ANN001
    rtol,  # noqa: ANN001
    atol,  # noqa: ANN001
    t_step,  # noqa: ANN001
    r,  # noqa: ANN001
    min_hip,  # noqa: ANN001
    G,  # noqa: ANN001
    grid_start,  # noqa: ANN001
    dt,  # noqa: ANN001
    last,  # noqa: ANN001
    T,  # noqa: ANN001
    X,  # noqa: ANN001
    U,  # noqa: ANN001
    F,  # noqa: ANN001
    n,  # noqa: ANN001
):
    """One segment of the closed loop (:func:`lcw.sim.dopri.integrate_segment_kernel`, its doc): from (t, y)
    to t_end or the first event, the samples from index n of T, X, U, F, the end state into y. Returns
    (status, t reached, ended_by code, samples so far, next step to try, right-hand side evaluations, accepted
    steps, rejected steps)."""
    ws = np.zeros(5)
    y5 = np.empty(6)
    ytmp = np.empty(6)
    ye = np.empty(6)
    ybest = np.empty(6)
    scratch = np.empty(6)
    K = np.empty((7, 6))
    Kp = np.empty((7, 6))
    gv = np.empty(3)
    g_old = np.empty(3)
    g_new = np.empty(3)
    n0 = n
    n_eval = 1
    n_acc = 0
    n_rej = 0
    status = 0
    ended = 0
    closed_loop_rhs(P, Cm, L, t, y, K[0], ws)
    if h <= 0.0:
        h = _initial_step(P, Cm, L, t, y, K[0], t_end, rtol, atol, ws)
        n_eval += 1
    h_next = h
    _event_values(y, r, min_hip, G, g_old)
    # the sample grid, spaced as numpy.arange(grid_start, ., dt) spaces it; tg: the next sample time
    delta = (grid_start + dt) - grid_start
    jg = 0
    tg = grid_start
    while tg <= t or tg <= last + 1e-12:
        if tg == t and tg > last + 1e-12:
            n = _store(P, Cm, L, t, y, T, X, U, F, n, scratch, ws)
        jg += 1
        tg = grid_start + dt if jg == 1 else grid_start + jg * delta
    uf = np.empty(5)
    rejected = False
    while t < t_end:
        # the step ends at t + h, or at the segment's end (end = 1), or at the next sample time (end = 2):
        # the samples are then step ends, with no extra evaluations
        hs = h
        end = 0
        if t + hs >= t_end:
            hs = t_end - t
            end = 1
        if tg < t_end - 1e-12 and tg < t + hs:
            hs = tg - t
            end = 2
        t_new = t_end if end == 1 else (tg if end == 2 else t + hs)
        n_eval += _stages(P, Cm, L, t, y, hs, K, ytmp, y5, ws)
        closed_loop_rhs(P, Cm, L, t_new, y5, K[6], ws)
        uf[:] = ws
        n_eval += 1
        err = _error_norm(K, hs, y, y5, rtol, atol)
        if not (err <= 1.0):  # rejected (or not finite)
            n_rej += 1
            fac = max(MIN_FACTOR, SAFETY * err**-0.2) if math.isfinite(err) else MIN_FACTOR
            h = hs * min(fac, 1.0)
            rejected = True
            if h < 10.0 * 2.220446049250313e-16 * max(abs(t), 1e-300):
                status = 1
                break
            continue
        n_acc += 1
        fac = MAX_FACTOR if err == 0.0 else min(MAX_FACTOR, max(MIN_FACTOR, SAFETY * err**-0.2))
        if rejected:
            fac = min(fac, 1.0)
        rejected = False
        h_next = h if end != 0 and hs < h else hs * fac  # a shortened step says nothing about h
        # events in this step
        _event_values(y5, r, min_hip, G, g_new)
        t_stop = t_new
        for which in range(3):
            up = g_old[which] <= 0.0 and g_new[which] >= 0.0
            down = g_old[which] >= 0.0 and g_new[which] <= 0.0
            if not (up if which == 0 else down):
                continue
            tau, ne = _locate(
                P,
                Cm,
                L,
                t,
                y,
                y5,
                K,
                hs,
                which,
                g_old[which],
                g_new[which],
                r,
                min_hip,
                G,
                Kp,
                ytmp,
                ye,
                ws,
                gv,
            )
            n_eval += ne
            te = t + tau if tau < hs else t_new
            if which == 0 and not (te > t_step + 1e-6 and ye[0] > ye[1]):
                continue  # the mid-stance crossing, or the impact that started the step
            if te <= t_stop:  # the guard comes first in this loop: a fall at the same time wins
                t_stop = te
                ended = which + 1
                ybest[:] = ye
        # samples in (t, t_stop]: the step's end, or (before an event) partial steps
        while tg <= t_stop:
            if tg == t_new and ended == 0:
                n = _put(tg, y5, uf, T, X, U, F, n)
            else:
                Kp[0, :] = K[0, :]
                n_eval += _stages(P, Cm, L, t, y, tg - t, Kp, ytmp, ye, ws)
                n = _store(P, Cm, L, tg, ye, T, X, U, F, n, scratch, ws)
            jg += 1
            tg = grid_start + dt if jg == 1 else grid_start + jg * delta
        if ended:
            t = t_stop
            y[:] = ybest
            break
        t = t_new
        y[:] = y5
        K[0, :] = K[6, :]
        g_old[:] = g_new
        if end != 1:
            h = h_next
    while n > n0 and T[n - 1] >= t - 1e-12:  # the grid stops short of the segment's end
        n -= 1
    if status == 0:
        n = _store(P, Cm, L, t, y, T, X, U, F, n, scratch, ws)
    return status, t, ended, n, h_next, n_eval, n_acc, n_rej


@njit(cache=True, error_model="numpy")
def fixed_steps(P, Cm, L, t, x0, h, n):  # noqa: ANN001, ANN201
    """n Dormand-Prince steps of length h from (t, x0), no step control (for the convergence test).

    Returns (x at t + n h, the embedded error estimate of the last step (6,))."""
    ws = np.zeros(5)
    y = x0.copy()
    y5 = np.empty(6)
    ytmp = np.empty(6)
    K = np.empty((7, 6))
    err = np.zeros(6)
    closed_loop_rhs(P, Cm, L, t, y, K[0], ws)
    for _ in range(n):
        _stages(P, Cm, L, t, y, h, K, ytmp, y5, ws)
        closed_loop_rhs(P, Cm, L, t + h, y5, K[6], ws)
        for i in range(6):
            e = 0.0
            for j in range(7):
                e += _E[j] * K[j, i]
            err[i] = h * e
        t += h
        y[:] = y5
        K[0, :] = K[6, :]
    return y, err
