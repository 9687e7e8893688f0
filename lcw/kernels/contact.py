"""The stance contact's limits on the hip torques, compiled: the feedback scale, the contact-feasible torque.

At a given state the stance reaction is affine in the two hip torques, ``F = F_c + A (u - u_c)`` (eqs. 1-3
with the stance foot at rest; ``u_c`` any torque, ``F_c`` the reaction under it, ``A = dF/du``), so the
limits

    |u_j| <= u_max,   F_y >= f_min,   |F_x| <= mu F_y

are seven half-planes ``g_i(u) = g_i(u_c) + b_i . (u - u_c) <= 0`` of the torque plane: the four sides of the
torque box and three rows of the contact, a convex polygon. Two uses:

- :func:`contact_scale`: the largest fraction lambda in [0, 1] of a feedback torque ``du`` that keeps every
  row the feedforward keeps (:meth:`lcw.planning.Tracker.feedback_scale`);
- :func:`feasible_torque`: the torque of the polygon nearest a command u_c, in the Euclidean metric of the
  torque plane (N m). On the torque box alone this is the actuators' saturation ``clip(u_c, -u_max,
  u_max)`` (the Euclidean projection onto a box is the clip per coordinate); with the contact's rows it is
  the nearest torque under which the stance foot holds. When the polygon is empty (no torque within the
  box keeps the contact) the torque box stays hard and the contact's rows soft: the torque is the one
  nearest u_c among the torques of the box whose worst contact row, as a distance in the torque plane
  (``g_i / |b_i|``, N m), is least. Both are continuous in u_c and in the rows.

The polygon's nearest point is found exactly by enumeration: u_c itself if it is feasible, else the
feasible projection onto one side or the feasible vertex of two sides that is nearest (the nearest point
of a convex polygon lies inside one side or at a vertex). The least worst violation over the box is a
convex piecewise-linear function's minimum, at a vertex of its pieces within the box: a corner of the box,
a box side's crossing with a line where two contact rows are equal, or the point where all three are.
All in scalars and tuples: no arrays are allocated.
"""

from __future__ import annotations

import math

from lcw.kernels import njit

ROWS = 7
"""The rows of the polygon: u_0 <= u_max, -u_0 <= u_max, u_1 <= u_max, -u_1 <= u_max (the torque box),
F_y >= f_min, F_x <= mu F_y, -F_x <= mu F_y (the contact)."""


@njit(cache=True, error_model="numpy", inline="always")
def _limit_row(scale, gi, bi):  # noqa: ANN001
    """One row of lambda = min(1, min_i {max(0, -g_i) / b_i : b_i > 0}) (as Python's min / max take them)."""
    if bi > 0.0:
        r = -gi
        if not (r > 0.0):
            r = 0.0
        r = r / bi
        if r < scale:
            return r
    return scale


@njit(cache=True, error_model="numpy", inline="always")
def contact_scale(lam, uf0, uf1, du0, du1, ffx, ffy, dfx, dfy, u_max, f_min, mu):  # noqa: ANN001, ANN201
    """``lam`` limited by the contact's rows at u = u_ff + lam du: |u_j| <= u_max, F_y >= f_min and
    |F_x| <= mu F_y, with the feedforward's values (uf, ffx, ffy) and their change along the feedback (du,
    dfx, dfy)."""
    lam = _limit_row(lam, uf0 - u_max, du0)
    lam = _limit_row(lam, -uf0 - u_max, -du0)
    lam = _limit_row(lam, uf1 - u_max, du1)
    lam = _limit_row(lam, -uf1 - u_max, -du1)
    lam = _limit_row(lam, f_min - ffy, -dfy)
    lam = _limit_row(lam, ffx - mu * ffy, dfx - mu * dfy)
    return _limit_row(lam, -ffx - mu * ffy, -dfx - mu * dfy)


@njit(cache=True, error_model="numpy")
def _nearest(g, bx, by, tol):  # noqa: ANN001
    """The point w nearest 0 with ``g_i + (bx_i, by_i) . w <= tol`` for every row (unit normals b_i):
    ``(w0, w1, found)``; found is False when no side's projection and no vertex is feasible (the polygon is
    empty, to the tolerance)."""
    if _inside(g, bx, by, tol, 0.0, 0.0):
        return 0.0, 0.0, True
    best = math.inf
    w0 = 0.0
    w1 = 0.0
    n = len(g)
    for i in range(n):
        if not (bx[i] != 0.0 or by[i] != 0.0):
            continue
        # the projection of 0 onto side i
        p0 = -g[i] * bx[i]
        p1 = -g[i] * by[i]
        d = p0 * p0 + p1 * p1
        if d < best and _inside(g, bx, by, tol, p0, p1):
            best, w0, w1 = d, p0, p1
        for j in range(i + 1, n):
            # the vertex of sides i and j
            det = bx[i] * by[j] - by[i] * bx[j]
            if abs(det) < 1e-12:
                continue
            p0 = (-g[i] * by[j] + g[j] * by[i]) / det
            p1 = (-g[j] * bx[i] + g[i] * bx[j]) / det
            d = p0 * p0 + p1 * p1
            if d < best and _inside(g, bx, by, tol, p0, p1):
                best, w0, w1 = d, p0, p1
    return w0, w1, best < math.inf


@njit(cache=True, error_model="numpy", inline="always")
def _inside(g, bx, by, tol, w0, w1):  # noqa: ANN001
    """Whether w satisfies every row to the tolerance."""
    for k in range(len(g)):
        if g[k] + bx[k] * w0 + by[k] * w1 > tol:
            return False
    return True


@njit(cache=True, error_model="numpy", inline="always")
def _worst(g, bx, by, w0, w1):  # noqa: ANN001
    """The worst of the contact rows (4-6) at w."""
    return max(g[4] + bx[4] * w0 + by[4] * w1, g[5] + bx[5] * w0 + by[5] * w1, g[6] + bx[6] * w0 + by[6] * w1)


@njit(cache=True, error_model="numpy")
def _least_violation(g, bx, by, lo0, hi0, lo1, hi1, tol):  # noqa: ANN001
    """The least worst contact row over the box lo <= w <= hi (module doc): (worst, w0, w1)."""
    best, b0, b1 = math.inf, 0.0, 0.0
    for c0 in (lo0, hi0):
        for c1 in (lo1, hi1):
            t = _worst(g, bx, by, c0, c1)
            if t < best:
                best, b0, b1 = t, c0, c1
    for i in range(4, ROWS):
        for j in range(i + 1, ROWS):
            # the line (b_i - b_j) . w = g_j - g_i across each side of the box
            ex, ey, r = bx[i] - bx[j], by[i] - by[j], g[j] - g[i]
            e, lo, hi = (ex, ey), (lo0, lo1), (hi0, hi1)
            for side in range(4):
                # the side w_k = lo_k or hi_k; the line gives the other coordinate o
                k = side // 2
                o = 1 - k
                fixed = lo[k] if side % 2 == 0 else hi[k]
                if abs(e[o]) < 1e-12:
                    continue
                free = (r - e[k] * fixed) / e[o]
                if not (lo[o] - tol <= free <= hi[o] + tol):
                    continue
                p0, p1 = (fixed, free) if k == 0 else (free, fixed)
                t = _worst(g, bx, by, p0, p1)
                if t < best:
                    best, b0, b1 = t, p0, p1
    # where all three contact rows are equal
    ax, ay, ra = bx[4] - bx[5], by[4] - by[5], g[5] - g[4]
    cx, cy, rc = bx[4] - bx[6], by[4] - by[6], g[6] - g[4]
    det = ax * cy - ay * cx
    if abs(det) > 1e-12:
        p0 = (ra * cy - ay * rc) / det
        p1 = (ax * rc - ra * cx) / det
        if lo0 - tol <= p0 <= hi0 + tol and lo1 - tol <= p1 <= hi1 + tol:
            t = _worst(g, bx, by, p0, p1)
            if t < best:
                best, b0, b1 = t, p0, p1
    return best, b0, b1


@njit(cache=True, error_model="numpy", inline="always")
def _unit(gi, ex, ey):  # noqa: ANN001
    """A row scaled to a unit normal (a distance in the torque plane); a row without a normal as it is."""
    n = math.sqrt(ex * ex + ey * ey)
    if not (n > 0.0):
        return gi, 0.0, 0.0
    return gi / n, ex / n, ey / n


@njit(cache=True, error_model="numpy")
def feasible_torque(uc0, uc1, fcx, fcy, a00, a01, a10, a11, u_max, f_min, mu):  # noqa: ANN001, ANN201
    """The torque (u0, u1) (N m) nearest the command u_c within the torque box and the contact's limits
    (module doc), with the reaction ``(F_x, F_y) = (fcx, fcy) + A (u - u_c)`` (N;
    A = ((a00, a01), (a10, a11)), N / (N m)); the least-violating torque of the box when no torque keeps the
    contact."""
    # the rows at u_c (g_i <= 0 is feasible) and their normals, as distances in the torque plane
    g4, x4, y4 = _unit(f_min - fcy, -a10, -a11)
    g5, x5, y5 = _unit(fcx - mu * fcy, a00 - mu * a10, a01 - mu * a11)
    g6, x6, y6 = _unit(-fcx - mu * fcy, -a00 - mu * a10, -a01 - mu * a11)
    g = (uc0 - u_max, -uc0 - u_max, uc1 - u_max, -uc1 - u_max, g4, g5, g6)
    if max(g[0], g[1], g[2], g[3], g4, g5, g6) <= 0.0:
        return uc0, uc1
    bx = (1.0, -1.0, 0.0, 0.0, x4, x5, x6)
    by = (0.0, 0.0, 1.0, -1.0, y4, y5, y6)
    tol = 1e-9 * (1.0 + u_max)
    w0, w1, found = _nearest(g, bx, by, tol)
    if not found:
        # no torque of the box keeps the contact: relax its rows by their least worst violation
        worst, m0, m1 = _least_violation(g, bx, by, -u_max - uc0, u_max - uc0, -u_max - uc1, u_max - uc1, tol)
        s = max(worst, 0.0) + tol
        relaxed = (g[0], g[1], g[2], g[3], g4 - s, g5 - s, g6 - s)
        w0, w1, found = _nearest(relaxed, bx, by, tol)
        if not found:
            w0, w1 = m0, m1
    # the box exactly (a vertex on it is found to rounding)
    return min(max(uc0 + w0, -u_max), u_max), min(max(uc1 + w1, -u_max), u_max)
