"""The p-parameterized family of leg reference trajectories S2_ref of eqs. (14)-(15).

At a decision instant tau (remaining time eta, eq. 13) the reference of each leg angle is a polynomial in
the normalized time ``s = (t - tau) / eta``, affine in the parameter p::

    z2_ref(t) = base(s; S2(tau), a(tau), S2^f) + B(s) p,        s in [0, 1]

Base (eq. 15 structurally, for every p):
  - mid-step decisions (the present acceleration ``a(tau)`` is known: the reference acceleration applied
    just before): the quartic with value, slope and curvature of the present (z2, dz2, ddz2) at s = 0 and
    value and slope of S2^f at s = 1. Re-planning therefore never makes the commanded acceleration (and
    so the torque) jump at a decision instant;
  - the first decision of a step (just after the impact, where the acceleration jumps anyway): the cubic
    Hermite polynomial with value and slope at both ends.

Bumps (the columns of B, p in rad = the bump's peak value): they vanish with value and slope at s = 1,
and with value, slope (and curvature when ``a(tau)`` is given) at s = 0, so (15) holds for every p:
  - first decision: ``s^2 (1-s)^3`` (peak at s = 0.4, "early") and ``s^3 (1-s)^2`` (peak at s = 0.6,
    "late");
  - later decisions: ``s^3 (1-s)^3`` (peak at s = 0.5, early) and ``s^4 (1-s)^2`` (peak at s = 2/3, late).
Which directions act how (measured on the default gait, derivative of psi+ = (q3+, dq3+) per rad of bump
peak, and RMS torque change per rad over the step; docs/rhc.md): at the first decision the swing-leg
bumps move mostly dq3+ (-0.64, -2.31 and -0.33, -1.54) for only 29 and 45 N m RMS: the swing leg is light
and moves the gravity torque about the stance foot, which integrates into the angular momentum, so it is the
cheap lever; the stance-leg bumps reach both components (-1.88, -1.56 and -0.31, +3.74) but cost 364 and
312 N m RMS (moving the hip moves the whole body, and the torso counter-rotates about 4.5 times as much).
Both levers fade during the step (by mid-step the swing-leg bumps are worth about a third, for twice the
torque): errors must be corrected early. Hence p = two bumps on each leg (n_p = 4) by default: the QP's
torque-change penalty then prefers the swing leg and uses the stance leg for what only it can do.

Why this family: the set {base + B p} is exactly the set of polynomials of degree <= 5 (first decision)
or <= 6 (later decisions) meeting the conditions of (15). A plan made at one decision, restricted to the
rest of the step, is again a polynomial of degree <= 6 with the same conditions at the next decision (its
own state and acceleration), so it belongs to the next decision's family: the family is time consistent,
re-planning can keep the current plan exactly (:meth:`ReferenceFamily.represent`).

Optional end parameters (``end_parameters=True``) add p entries that move the step end
``S2^f -> S2^f + (d_alpha, -d_alpha, d_dq1f, d_dq2f)`` (eq. 12 calls S2^f a design parameter to be
parameterized); the step angle moves both legs so that the end stays on the guard q1 + q2 = 0. The
reference stays affine in p, so the sensitivities below are still exact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.kernels.polynomial import evaluate_many, partials_many, reference_partials, reference_state_array

DEGREE = 6

_BINOMIAL = [(math.comb(k, j), k, j) for k in range(DEGREE + 1) for j in range(k + 1)]
"""(C(k, j), k, j) for 0 <= j <= k <= DEGREE."""
_LOWER = [k * (DEGREE + 1) + j for _, k, j in _BINOMIAL]
"""Their places in a (DEGREE + 1)^2 array read row by row."""

# Bump bases as coefficient vectors in s (ascending powers), normalized to a peak value of 1.


def _poly_from_roots(a: int, b: int) -> np.ndarray:
    """Coefficients of s^a (1 - s)^b, ascending, padded to DEGREE + 1."""
    c = np.zeros(DEGREE + 1)
    for k in range(b + 1):
        c[a + k] = math.comb(b, k) * (-1.0) ** k
    peak_s = a / (a + b)
    peak = peak_s**a * (1.0 - peak_s) ** b
    return c / peak


BUMPS_FIRST = (_poly_from_roots(2, 3), _poly_from_roots(3, 2))
"""Bumps of the first decision of a step: s^2 (1-s)^3 and s^3 (1-s)^2, unit peak."""
BUMPS_LATER = (_poly_from_roots(3, 3), _poly_from_roots(4, 2))
"""Bumps of the later decisions: s^3 (1-s)^3 and s^4 (1-s)^2, unit peak."""


def _base_coefficients(
    eta: float, z0: float, v0: float, a0: float | None, zf: float, vf: float
) -> np.ndarray:
    """Coefficients (ascending in s) of the base polynomial meeting (15) (and ddz(0) = a0 if given)."""
    c = np.zeros(DEGREE + 1)
    c[0] = z0
    c[1] = eta * v0
    if a0 is None:  # cubic: c2 + c3 = r0, 2 c2 + 3 c3 = r1
        r0 = zf - c[0] - c[1]
        r1 = eta * vf - c[1]
        c[3] = r1 - 2.0 * r0
        c[2] = r0 - c[3]
    else:  # quartic: c3 + c4 = r0, 3 c3 + 4 c4 = r1
        c[2] = 0.5 * eta**2 * a0
        r0 = zf - c[0] - c[1] - c[2]
        r1 = eta * vf - c[1] - 2.0 * c[2]
        c[4] = r1 - 3.0 * r0
        c[3] = r0 - c[4]
    return c


def _end_basis(eta: float, cubic: bool) -> tuple[np.ndarray, np.ndarray]:
    """d(base coefficients)/d zf and /d vf (the base is linear in the end state)."""
    dz = _base_coefficients(eta, 0.0, 0.0, None if cubic else 0.0, 1.0, 0.0)
    dv = _base_coefficients(eta, 0.0, 0.0, None if cubic else 0.0, 0.0, 1.0)
    return dz, dv


class Reference:
    """One member of the family: the leg references on [tau, tau + eta] (and their extrapolation after).

    ``coefficients`` (2, DEGREE+1): polynomial of each leg angle in s (rad); ``basis`` (2, DEGREE+1, n_p):
    the derivative of the coefficients with respect to p. After ``s = 1`` (an impact that comes a little
    late) :meth:`evaluate` continues with the end acceleration.
    """

    def __init__(
        self, t0: float, eta: float, coefficients: np.ndarray, basis: np.ndarray, p: np.ndarray
    ) -> None:
        if not eta > 0.0:
            raise ValueError(f"remaining time eta must be > 0 s, got {eta} s")
        self.t0 = float(t0)
        self.eta = float(eta)
        self.coefficients = np.ascontiguousarray(coefficients, dtype=float)
        self.basis = np.ascontiguousarray(basis, dtype=float)
        self.p = np.asarray(p, dtype=float)

    @property
    def t_end(self) -> float:
        """Planned impact time tau + eta (s)."""
        return self.t0 + self.eta

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z2, dz2, ddz2) of the reference at absolute time t (rad, rad/s, rad/s^2).

        After the planned impact (an impact that comes late) the reference continues with the constant
        acceleration it has at ``t_end`` (a polynomial of degree 6 would run away).
        """
        return reference_state_array(self.coefficients, self.t0, self.eta, math.inf, float(t))

    def partials(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """d(z2, dz2, ddz2)/dp at time t, each (2, n_p) (exact: the reference is affine in p)."""
        n = self.basis.shape[2]
        Z, V, A = np.zeros((2, n)), np.zeros((2, n)), np.zeros((2, n))
        reference_partials(self.basis, self.t0, self.eta, float(t), Z, V, A)
        return Z, V, A

    def evaluate_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z2, dz2, ddz2) at the times ts, each (len(ts), 2) (same continuation as :meth:`evaluate`)."""
        return evaluate_many(self.coefficients, self.t0, self.eta, np.asarray(ts, dtype=float))

    def partials_many(self, ts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """d(z2, dz2, ddz2)/dp at the times ts, each (len(ts), 2, n_p)."""
        return partials_many(self.basis, self.t0, self.eta, np.asarray(ts, dtype=float))

    def coefficients_on(self, t0: float, eta: float) -> np.ndarray:
        """The coefficients (2, DEGREE+1) of this polynomial in ``s' = (t - t0) / eta`` (no continuation past
        t_end: the caller's interval is inside this reference's). With ``s = alpha + beta s'``,
        ``alpha = (t0 - self.t0) / self.eta`` and ``beta = eta / self.eta``,
        ``s^k = sum_j C(k, j) alpha^(k-j) beta^j s'^j``."""
        alpha = (t0 - self.t0) / self.eta
        beta = eta / self.eta
        K = DEGREE + 1
        a = [alpha**i for i in range(K)]
        b = [beta**i for i in range(K)]
        T = np.zeros(K * K)  # T[k, j]: coefficient of s'^j in s^k, row by row
        T[_LOWER] = [c * a[k - j] * b[j] for c, k, j in _BINOMIAL]
        return self.coefficients @ T.reshape(K, K)

    def with_parameters(self, p: np.ndarray) -> Reference:
        """The member of the same family with parameter p."""
        p = np.asarray(p, dtype=float)
        c = self.coefficients + self.basis @ (p - self.p)
        return Reference(self.t0, self.eta, c, self.basis, p)


@dataclass(frozen=True)
class ReferenceFamily:
    """The family S2_ref of eq. (14): which entries p has.

    Attributes:
        bump_joints: leg angles (0 = stance q1, 1 = swing q2) that get the two bumps each.
        end_parameters: if True, p also holds offsets (d_alpha, d_dq1f, d_dq2f) of the step end S2^f
            (rad, rad/s, rad/s): z2^f += (d_alpha, -d_alpha) keeps the end on the guard q1 + q2 = 0.
    """

    bump_joints: tuple[int, ...] = (0, 1)
    end_parameters: bool = False

    def __post_init__(self) -> None:
        if not self.bump_joints and not self.end_parameters:
            raise ValueError("the reference family needs at least one bump joint or the end parameters")
        if any(j not in (0, 1) for j in self.bump_joints) or len(set(self.bump_joints)) != len(
            self.bump_joints
        ):
            raise ValueError(f"bump_joints must be distinct entries of (0, 1), got {self.bump_joints}")

    @property
    def dimension(self) -> int:
        """Number of entries of p (the same at every decision instant)."""
        return 2 * len(self.bump_joints) + (3 if self.end_parameters else 0)

    def labels(self) -> list[str]:
        """Names of the p entries, in order."""
        names = []
        for j in self.bump_joints:
            names += [f"q{j + 1} early bump (rad)", f"q{j + 1} late bump (rad)"]
        if self.end_parameters:
            names += ["step angle offset (rad)", "dq1f offset (rad/s)", "dq2f offset (rad/s)"]
        return names

    def build(
        self,
        t0: float,
        eta: float,
        z0: np.ndarray,
        v0: np.ndarray,
        a0: np.ndarray | None,
        zf: np.ndarray,
        vf: np.ndarray,
        p: np.ndarray | None = None,
        start_directions: bool = False,
    ) -> Reference:
        """The reference of eq. (14) from S2(tau) = (z0, v0), present acceleration a0 (None at the first
        decision of a step), to S2^f = (zf, vf) at tau + eta, with parameter p (default 0).

        With ``start_directions`` the reference gets 4 more p entries after the family's own: offsets of
        the start state (z0_1, z0_2, dz0_1, dz0_2) (rad, rad/s). They are not decision variables; they
        give the exact derivative of the reference with respect to where the step starts (used by the
        two-step prediction, whose second step starts at the predicted post-impact state).
        """
        if not (eta > 0.0 and math.isfinite(eta)):
            raise ValueError(f"remaining time eta must be a positive finite number of s, got {eta}")
        cubic = a0 is None
        n = self.dimension + (4 if start_directions else 0)
        coeffs = np.zeros((2, DEGREE + 1))
        basis = np.zeros((2, DEGREE + 1, n))
        for j in range(2):
            coeffs[j] = _base_coefficients(eta, z0[j], v0[j], None if a0 is None else a0[j], zf[j], vf[j])
        bumps = BUMPS_FIRST if cubic else BUMPS_LATER
        col = 0
        for j in self.bump_joints:
            for b in bumps:
                basis[j, :, col] = b
                col += 1
        if self.end_parameters:
            dz, dv = _end_basis(eta, cubic)
            basis[0, :, col] = dz
            basis[1, :, col] = -dz
            for j in range(2):
                basis[j, :, col + 1 + j] = dv
            col += 3
        if start_directions:
            a_start = None if cubic else 0.0
            dz0 = _base_coefficients(eta, 1.0, 0.0, a_start, 0.0, 0.0)
            dv0 = _base_coefficients(eta, 0.0, 1.0, a_start, 0.0, 0.0)
            for j in range(2):
                basis[j, :, col + j] = dz0
                basis[j, :, col + 2 + j] = dv0
        p_arr = np.zeros(n) if p is None else np.asarray(p, dtype=float)
        if p_arr.shape != (n,):
            raise ValueError(f"p must have shape ({n},), got {p_arr.shape}")
        return Reference(t0, eta, coeffs + basis @ p_arr, basis, p_arr)

    def represent(self, previous: Reference, new: Reference) -> np.ndarray:
        """The p of ``new``'s family member closest to ``previous`` over the new horizon.

        ``previous`` on [new.t0, new.t_end] is the polynomial ``previous.coefficients`` re-expanded in the new
        normalized time (``s_old = alpha + beta s_new``, :meth:`Reference.coefficients_on`); p is the least-
        squares solution of ``basis p = that - new's base`` over the polynomial coefficients. With the state
        and acceleration of ``new`` taken from ``previous`` at ``new.t0`` and the same end, ``previous`` is
        exactly a member (time consistency) and the residual is at rounding level.
        """
        n = self.dimension
        base = new.coefficients - new.basis @ new.p  # the member with p = 0
        target = previous.coefficients_on(new.t0, new.eta)
        A = new.basis[:, :, :n].reshape(-1, n)  # rows (leg, power)
        return np.linalg.lstsq(A, (target - base).reshape(-1), rcond=None)[0]
