"""The leg reference polynomial of :class:`lcw.planning.Reference`, compiled: its value, rate and
acceleration, and their partials in p, by Horner's scheme.

A reference is ``z2_ref(t) = sum_k C[:, k] s^k`` with ``s = (t - t0) / eta`` on [t0, t0 + eta], affine in p
with ``dC/dp = basis`` (2, K, n_p). Past its end (an impact that comes late) it continues with its end
acceleration a_e faded to zero with the time constant ``fade`` (s), ``a(t_e + h) = a_e exp(-h / fade)``, the
rate and the angle its integrals, so that the commanded acceleration stays continuous; ``fade = 0`` holds
the end velocity at once (zero acceleration), ``fade = inf`` keeps the end acceleration. One implementation
for the Python :class:`lcw.planning.Reference`, the compiled prediction and the tracking law of
:mod:`lcw.kernels.laws`.
"""

from __future__ import annotations

import numpy as np

from lcw.kernels import njit


@njit(cache=True, error_model="numpy", inline="always")
def horner(c, s):  # noqa: ANN001, ANN201
    """(p(s), p'(s), p''(s)) of the polynomial with ascending coefficients c (1-D)."""
    p = 0.0
    dp = 0.0
    ddp = 0.0
    for k in range(c.shape[0] - 1, -1, -1):
        ddp = ddp * s + 2.0 * dp
        dp = dp * s + p
        p = p * s + c[k]
    return p, dp, ddp


@njit(cache=True, error_model="numpy", inline="always")
def reference_state(coeffs, t0, eta, fade, t):  # noqa: ANN001, ANN201
    """(z0, z1, dz0, dz1, ddz0, ddz1) of the reference at time t (rad, rad/s, rad/s^2), with its continuation
    past ``t0 + eta`` (module doc; ``fade`` in s)."""
    t_end = t0 + eta
    s = ((t if t <= t_end else t_end) - t0) / eta
    z0, d0, dd0 = horner(coeffs[0], s)
    z1, d1, dd1 = horner(coeffs[1], s)
    r0 = d0 / eta
    r1 = d1 / eta
    a0 = dd0 / (eta * eta)
    a1 = dd1 / (eta * eta)
    if t > t_end:
        dt = t - t_end
        if fade == 0.0:
            z0 += r0 * dt
            z1 += r1 * dt
            a0 = 0.0
            a1 = 0.0
        elif fade < np.inf:
            e = np.exp(-dt / fade)
            w = fade * (1.0 - e)
            z0 += r0 * dt + a0 * fade * (dt - w)
            z1 += r1 * dt + a1 * fade * (dt - w)
            r0 += a0 * w
            r1 += a1 * w
            a0 *= e
            a1 *= e
        else:
            z0 += r0 * dt + 0.5 * a0 * dt * dt
            z1 += r1 * dt + 0.5 * a1 * dt * dt
            r0 += a0 * dt
            r1 += a1 * dt
    return z0, z1, r0, r1, a0, a1


@njit(cache=True, error_model="numpy")
def legs_off(coeffs, t0, eta, fade, t, x, ez, ev):  # noqa: ANN001, ANN201
    """The legs of the state x = (q, dq) (rad, rad/s) off the reference at t: |z2 - z2_ref| > ez (rad) or
    |dz2 - dz2_ref| > ev (rad/s) for either leg, as :func:`lcw.rhc.schedule.legs_off_reference` compares
    them (the same operations, so the same verdict)."""
    z0, z1, r0, r1, _a0, _a1 = reference_state(coeffs, t0, eta, fade, t)
    return abs(x[0] - z0) > ez or abs(x[1] - z1) > ez or abs(x[3] - r0) > ev or abs(x[4] - r1) > ev


@njit(cache=True, error_model="numpy")
def reference_partials(basis, t0, eta, t, Z, V, A):  # noqa: ANN001, ANN201
    """d(z2, dz2, ddz2)/dp at time t into Z, V, A (2, n_p), with the end-acceleration continuation past the
    end (the reference is affine in p: these are exact)."""
    t_end = t0 + eta
    s = ((t if t <= t_end else t_end) - t0) / eta
    dt = t - t_end if t > t_end else 0.0
    for leg in range(2):
        for d in range(basis.shape[2]):
            p, dp, ddp = horner(basis[leg, :, d], s)
            r = dp / eta
            a = ddp / (eta * eta)
            Z[leg, d] = p + r * dt + 0.5 * a * dt * dt
            V[leg, d] = r + a * dt
            A[leg, d] = a


@njit(cache=True, error_model="numpy")
def reference_at(coeffs, basis, eta, s, z, v, acc, Zp, Vp, Ap):  # noqa: ANN001, ANN201
    """The reference at normalized time s in [0, 1]: (z2, dz2, ddz2) into z, v, acc and their partials in p
    into the first ``basis.shape[2]`` columns of Zp, Vp, Ap (the other columns stay zero)."""
    for leg in range(2):
        p, dp, ddp = horner(coeffs[leg], s)
        z[leg] = p
        v[leg] = dp / eta
        acc[leg] = ddp / (eta * eta)
        for d in range(Zp.shape[1]):
            Zp[leg, d] = 0.0
            Vp[leg, d] = 0.0
            Ap[leg, d] = 0.0
        for d in range(basis.shape[2]):
            p, dp, ddp = horner(basis[leg, :, d], s)
            Zp[leg, d] = p
            Vp[leg, d] = dp / eta
            Ap[leg, d] = ddp / (eta * eta)


@njit(cache=True, error_model="numpy")
def evaluate_many(coeffs, t0, eta, ts):  # noqa: ANN001, ANN201
    """(z2, dz2, ddz2) at the times ts, each (len(ts), 2) (end-acceleration continuation)."""
    n = ts.shape[0]
    z = np.empty((n, 2))
    v = np.empty((n, 2))
    a = np.empty((n, 2))
    for i in range(n):
        z[i, 0], z[i, 1], v[i, 0], v[i, 1], a[i, 0], a[i, 1] = reference_state(coeffs, t0, eta, np.inf, ts[i])
    return z, v, a


@njit(cache=True, error_model="numpy")
def reference_state_array(coeffs, t0, eta, fade, t):  # noqa: ANN001, ANN201
    """:func:`reference_state` as three (2,) arrays."""
    z0, z1, r0, r1, a0, a1 = reference_state(coeffs, t0, eta, fade, t)
    return np.array([z0, z1]), np.array([r0, r1]), np.array([a0, a1])


@njit(cache=True, error_model="numpy")
def partials_many(basis, t0, eta, ts):  # noqa: ANN001, ANN201
    """d(z2, dz2, ddz2)/dp at the times ts, each (len(ts), 2, n_p)."""
    n = ts.shape[0]
    Z = np.zeros((n, 2, basis.shape[2]))
    V = np.zeros((n, 2, basis.shape[2]))
    A = np.zeros((n, 2, basis.shape[2]))
    for i in range(n):
        reference_partials(basis, t0, eta, ts[i], Z[i], V[i], A[i])
    return Z, V, A
