"""Input-output linearization of the directly controlled coordinates z2 = (q1, q2) (eq. 11).

Between two decision instants the legs follow the reference of :mod:`lcw.reference`. The commanded leg
acceleration is ``v = ddz2_ref + Kd (dz2_ref - dz2) + Kp (z2_ref - z2)``; the hip torques that produce it
come from the three rows of eq. (1), ``M ddq + N + G = S u`` with ``ddq = (v, ddq3)``: three linear
equations in the three unknowns (u1, u2, ddq3). The unactuated combination ``a^T`` (a = (1, 1, 1)) gives
ddq3 (the torso's response), then rows 0 and 1 give u (S's upper block is the identity). With the exact
model the closed-loop leg error obeys ``e'' + Kd e' + Kp e = 0``, so a reference that starts at the present
state is tracked with zero error.

**Contact- and torque-aware feedback** (optional, :class:`TrackingLimits`). At a given state the whole
single-support solution is affine in the commanded leg acceleration v: ``ddq3 = c0 + c^T v`` (the
unactuated row of eq. 1), and the generalized forces of the extended model with the stance foot at rest,
``tau_e = tau_e0 + M_e[:, :3] ddq`` (eq. 3 with the foot's acceleration zero), give both the hip torques
u (rows 0-1) and the ground reaction (F_x, F_y) of eq. (2) (rows 3-4). The limits
``|u_j| <= u_max``, ``F_y >= F_min`` and ``|F_x| <= (mu - margin) F_y`` are therefore seven affine
inequalities ``g_i(v) <= 0``. The feedback part ``d = Kd (dz2_ref - dz2) + Kp (z2_ref - z2)`` of v is scaled
by the largest ``lambda in [0, 1]`` for which every inequality that the feedforward ``v_ff = ddz2_ref``
satisfies still holds at ``v_ff + lambda d``:

    lambda = min(1, min_i {max(0, -g_i(v_ff)) / (b_i . d) : b_i . d > 0}),   b_i = dg_i/dv.

lambda is a continuous (piecewise smooth) function of the state and the reference, so the closed loop
stays an ODE with a Lipschitz right-hand side (no switching, no chattering); far from the limits it is 1
and the tracker is the plain computed torque above. Inequalities the feedforward already violates only
stop the feedback from making them worse (lambda_i = 0 when b_i . d > 0).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.model import Walker
from lcw.stance_dynamics import StanceDynamics


@dataclass(frozen=True)
class TrackingLimits:
    """Limits the tracker's PD feedback must respect (see the module doc).

    Attributes:
        u_max: hip torque bound |u_j| (N m), > 0.
        mu: friction coefficient of the stance contact, > 0.
        friction_margin: the feedback keeps |F_x| <= (mu - friction_margin) F_y, in [0, mu).
        min_normal_force: the feedback keeps F_y >= this (N), >= 0.
    """

    u_max: float = 150.0
    mu: float = 0.8
    friction_margin: float = 0.05
    min_normal_force: float = 20.0

    def __post_init__(self) -> None:
        checks = {
            "u_max": self.u_max > 0 and math.isfinite(self.u_max),
            "mu": self.mu > 0 and math.isfinite(self.mu),
            "friction_margin": 0 <= self.friction_margin < self.mu,
            "min_normal_force": self.min_normal_force >= 0 and math.isfinite(self.min_normal_force),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(
                    f"TrackingLimits.{name} out of range: {getattr(self, name)!r} (u_max N m > 0, mu > 0, "
                    "0 <= friction_margin < mu, min_normal_force N >= 0)"
                )


@dataclass(frozen=True)
class TrackingGains:
    """PD gains of the linearized leg error dynamics: natural frequency (rad/s) and damping ratio.

    ``limits``: if given, the PD feedback is scaled down so that it keeps the hip torques and the stance
    reaction within :class:`TrackingLimits` (module doc); None (default) is the plain computed torque.
    """

    frequency: float = 30.0
    damping: float = 1.0
    limits: TrackingLimits | None = None

    def __post_init__(self) -> None:
        if not self.frequency > 0:
            raise ControllerError(f"tracking frequency must be > 0 rad/s, got {self.frequency} rad/s")
        if not self.damping > 0:
            raise ControllerError(f"tracking damping ratio must be > 0, got {self.damping}")
        if self.limits is not None and not isinstance(self.limits, TrackingLimits):
            raise ControllerError(f"tracking limits must be a TrackingLimits or None, got {self.limits!r}")

    @property
    def kp(self) -> float:
        """Kp = w^2 (1/s^2)."""
        return self.frequency**2

    @property
    def kd(self) -> float:
        """Kd = 2 zeta w (1/s)."""
        return 2.0 * self.damping * self.frequency


@dataclass(frozen=True)
class AffineStance:
    """The single-support solution at one state as an affine function of the commanded leg acceleration v.

    ``ddq3 = c0 + c @ v`` (rad/s^2); ``u = u0 + U @ v`` (N m); ``(F_x, F_y) = f0 + Fv @ v`` (N).
    """

    c0: float
    c: np.ndarray
    u0: np.ndarray
    U: np.ndarray
    f0: np.ndarray
    Fv: np.ndarray


class Tracker:
    """Computed-torque tracking of a leg reference on the Pinocchio model (own workspace)."""

    def __init__(self, walker: Walker, gains: TrackingGains | None = None) -> None:
        self.walker = walker
        self.dynamics = StanceDynamics(walker)
        self.gains = gains or TrackingGains()
        self._a = self.dynamics.unactuated_direction
        self.last_scale = 1.0
        """The feedback scale lambda of the last :meth:`torque` call (1 without limits)."""

    def commanded_acceleration(
        self, q: np.ndarray, dq: np.ndarray, z_ref: np.ndarray, dz_ref: np.ndarray, ddz_ref: np.ndarray
    ) -> np.ndarray:
        """v = ddz2_ref + Kd (dz2_ref - dz2) + Kp (z2_ref - z2) (rad/s^2)."""
        g = self.gains
        return ddz_ref + g.kd * (dz_ref - dq[:2]) + g.kp * (z_ref - q[:2])

    def solve(self, q: np.ndarray, dq: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, float]:
        """(u, ddq3) with ``M (v, ddq3) + N + G = S u`` (N m, rad/s^2)."""
        Q = self.dynamics.rnea(q, dq, np.array([v[0], v[1], 0.0]))[:3]
        m3 = self.dynamics.mass_matrix(q)[:, 2]
        ddq3 = -float(self._a @ Q) / float(self._a @ m3)
        u = (Q + m3 * ddq3)[:2]
        return u, ddq3

    def affine(self, q: np.ndarray, dq: np.ndarray) -> AffineStance:
        """ddq3, u and the stance reaction as affine functions of v (eqs. 1-3, stance foot at rest)."""
        tau0 = self.dynamics.rnea(q, dq, np.zeros(3))  # (Q1, Q2, Q3, F_x, F_y) at ddq = 0
        Me = self.walker.extended_mass_matrix(q)[:, :3]  # d tau_e / d ddq
        a = self._a
        s = float(a @ Me[:3, 2])
        c0 = -float(a @ tau0[:3]) / s
        c = -(a @ Me[:3, :2]) / s
        t0 = tau0 + Me[:, 2] * c0
        T = Me[:, :2] + np.outer(Me[:, 2], c)
        return AffineStance(c0, c, t0[:2], T[:2], t0[3:5], T[3:5])

    def feedback_scale(self, aff: AffineStance, v_ff: np.ndarray, d: np.ndarray) -> float:
        """lambda of the module doc: the largest fraction of the feedback d that keeps the limits."""
        lim = self.gains.limits
        if lim is None:
            return 1.0
        mu = lim.mu - lim.friction_margin
        u = aff.u0 + aff.U @ v_ff
        f = aff.f0 + aff.Fv @ v_ff
        du = aff.U @ d
        df = aff.Fv @ d
        # rows g_i(v_ff) <= 0 and their change b_i . d along the feedback
        g = np.array(
            [
                u[0] - lim.u_max,
                -u[0] - lim.u_max,
                u[1] - lim.u_max,
                -u[1] - lim.u_max,
                lim.min_normal_force - f[1],
                f[0] - mu * f[1],
                -f[0] - mu * f[1],
            ]
        )
        b = np.array([du[0], -du[0], du[1], -du[1], -df[1], df[0] - mu * df[1], -df[0] - mu * df[1]])
        scale = 1.0
        for gi, bi in zip(g, b, strict=True):
            if bi > 0.0:
                scale = min(scale, max(0.0, -gi) / bi)
        return scale

    def torque(
        self, q: np.ndarray, dq: np.ndarray, z_ref: np.ndarray, dz_ref: np.ndarray, ddz_ref: np.ndarray
    ) -> np.ndarray:
        """Hip torques u = (u1, u2) (N m) that make z2 track the reference (with the feedback scaled to the
        limits, if any)."""
        if self.gains.limits is None:
            return self.solve(q, dq, self.commanded_acceleration(q, dq, z_ref, dz_ref, ddz_ref))[0]
        g = self.gains
        d = g.kd * (dz_ref - dq[:2]) + g.kp * (z_ref - q[:2])
        aff = self.affine(q, dq)
        lam = self.feedback_scale(aff, ddz_ref, d)
        self.last_scale = lam
        return aff.u0 + aff.U @ (ddz_ref + lam * d)
