"""The compiled integrator: one single-support segment of the closed loop in one Numba call.

Between two decisions the closed loop is "plant of eq. (1) + the controller's law in force", both on
point-mass models (:class:`lcw.model.point_mass.PointMassModel`; the plant's and the controller's may
differ, e.g. a wrong torso mass). From Python every right-hand side costs tens of microseconds; the
arithmetic is a few hundred flops. This module integrates a whole segment in one compiled call, for any
law of :mod:`lcw.kernels.laws` (the law object says which, and how accurately it must be integrated:
:attr:`lcw.sim.CompiledLaw.accuracy_factor`).

Integrator: the embedded Runge-Kutta pair 5(4) of Dormand & Prince (J. Comput. Appl. Math. 6, 1980, the
"RK5(4)7M" tableau), first-same-as-last, local extrapolation (the 5th-order solution is propagated), error
norm ``sqrt(mean((err_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)) <= 1``, step factor
``0.9 err^(-1/5)`` within [0.2, 10] (no growth just after a rejection), starting step by the heuristic of
Hairer, Norsett & Wanner (Solving ODEs I, sec. II.4).
Events (the same as the SciPy path, :mod:`lcw.sim.scipy_path`): a sign change of the event function between
the ends of an accepted step (``g <= 0 <= g_new`` upward, ``g >= 0 >= g_new`` downward) is located by the
Illinois variant of regula falsi on the length of a partial step re-taken from the accepted step's start,
so the event state is a genuine 5th-order Runge-Kutta state, on the event surface to rounding. The steps
end on the simulator's sample times, so the samples are step ends; only the samples before an event inside a
step are partial steps, taken the same way. No dense-output formula is used.
"""

from __future__ import annotations

import math
from fractions import Fraction as Fr

import numpy as np

from lcw.kernels import njit
from lcw.kernels.laws import closed_loop_rhs
from lcw.model.point_mass import PointMassModel
from lcw.sim.hybrid import DEFAULT_GUARD, Segment, failed_segment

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

ENDED_BY = (None, "impact", "hip", "torso")
"""What ended a segment, by the kernel's code (0: the segment's end time)."""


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
def integrate_segment_kernel(  # noqa: ANN201
    P,  # noqa: ANN001
    Cm,  # noqa: ANN001
    L,  # noqa: ANN001
    t,  # noqa: ANN001
    t_end,  # noqa: ANN001
    x0,  # noqa: ANN001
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
    cap,  # noqa: ANN001
):
    """Integrate the closed loop from (t, x0) to t_end or the first event (see the module doc).

    P, Cm: plant and controller models (:attr:`lcw.model.point_mass.PointMassModel.args`); L: the law
    (its ``kernel_args``, :mod:`lcw.kernels.laws`).
    h: first step to try (<= 0: choose). Events: the guard G (:func:`_event_values`) counts only after
    ``t_step + 1e-6`` (the step's start) and with q1 > q2; r (m), min_hip (m) of the hip event. Samples: the
    times ``grid_start + j dt`` (as numpy.arange spaces them) after ``last + 1e-12`` and before the segment's
    end ``- 1e-12``, then the end itself; at most ``cap``.

    Returns (status: 0 ok, 1 step size underflow; t reached (s); state there (6,); ended_by code
    (:data:`ENDED_BY`); sample times, states, u, F; next step to try (s); right-hand side evaluations;
    accepted steps; rejected steps).
    """
    ws = np.zeros(5)
    y = x0.copy()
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
    T = np.empty(cap)
    X = np.empty((cap, 6))
    U = np.empty((cap, 2))
    F = np.empty((cap, 2))
    n = 0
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
    while n > 0 and T[n - 1] >= t - 1e-12:  # the grid stops short of the segment's end
        n -= 1
    if status == 0:
        n = _store(P, Cm, L, t, y, T, X, U, F, n, scratch, ws)
    return (
        status,
        t,
        y,
        ended,
        T[:n].copy(),
        X[:n].copy(),
        U[:n].copy(),
        F[:n].copy(),
        h_next,
        n_eval,
        n_acc,
        n_rej,
    )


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


def integrate_segment(
    plant: PointMassModel,
    law_args: tuple,
    accuracy_factor: float,
    t: float,
    t_end: float,
    x: np.ndarray,
    *,
    rtol: float,
    atol: float,
    step_start: float,
    min_hip_height: float,
    hip_radius: float,
    sample_start: float,
    sample_dt: float,
    last_sample: float,
    first_step: float = 0.0,
    guard: np.ndarray | None = None,
) -> tuple[Segment, float]:
    """Integrate the closed loop ``plant`` + ``law`` from (t, x) to t_end or the first event (module doc).
    Returns the :class:`lcw.sim.hybrid.Segment` (failed if the step size underflowed: the state stopped
    being integrable) and the step size (s) to try first in the next segment.

    Args:
        plant: the plant's point-mass model; law_args: the kernel arguments of the controller's law in force
            (:meth:`lcw.sim.CompiledLaw.kernel_args`).
        accuracy_factor: the step control holds the local error below this factor times ``rtol``, ``atol``
            (:attr:`lcw.sim.CompiledLaw.accuracy_factor`).
        rtol, atol: the simulator's tolerances (relative; rad and rad/s).
        step_start: start time of the present step (s): the guard counts only after step_start + 1e-6 s.
        min_hip_height: hip height (m) below which the walker has fallen; hip_radius: leg length r (m).
        sample_start, sample_dt, last_sample: the sample grid ``sample_start + j sample_dt`` (s), kept after
            ``last_sample + 1e-12`` and before the segment's end ``- 1e-12``; the end is always sampled.
        first_step: the step size (s) to try first (<= 0: chosen by the starting-step heuristic).
        guard: the guard's kernel arguments (:meth:`lcw.sim.hybrid.Guard.kernel_args`; default
            :class:`lcw.sim.hybrid.FootContact`).
    """
    cap = max(int(math.ceil((t_end - sample_start) / sample_dt)), 0) + 3
    x = np.ascontiguousarray(x, dtype=float)
    C, L = law_args
    factor = float(accuracy_factor)
    G = np.ascontiguousarray(DEFAULT_GUARD.kernel_args() if guard is None else guard, dtype=float)
    out = integrate_segment_kernel(
        plant.args,
        C,
        L,
        float(t),
        float(t_end),
        x,
        float(first_step),
        factor * float(rtol),
        factor * float(atol),
        float(step_start),
        float(hip_radius),
        float(min_hip_height),
        G,
        float(sample_start),
        float(sample_dt),
        float(last_sample),
        cap,
    )
    status, t_out, x_out, ended, ts, xs, us, fs, h_next, n_eval, n_acc, _n_rej = out
    if status != 0:
        return failed_segment(float(t_out), x, "required step size is less than the spacing of numbers"), 0.0
    segment = Segment(float(t_out), x_out, ENDED_BY[ended], ts, xs, us, fs, int(n_eval), int(n_acc))
    return segment, float(h_next)
