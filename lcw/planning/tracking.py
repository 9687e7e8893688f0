"""Input-output linearization of the directly controlled coordinates z2 = (q1, q2) (eq. 11).

Between two decision instants the legs follow the reference of :mod:`lcw.planning.reference`. The commanded
leg acceleration is ``v = ddz2_ref + Kd (dz2_ref - dz2) + Kp (z2_ref - z2)``; the hip torques that produce it
come from the three rows of eq. (1), ``M ddq + N + G = S u`` with ``ddq = (v, ddq3)``: three linear
equations in the three unknowns (u1, u2, ddq3). The unactuated combination ``a^T`` (a = (1, 1, 1)) gives
ddq3 (the torso's response), then rows 0 and 1 give u (S's upper block is the identity). With the exact
model the closed-loop leg error obeys ``e'' + Kd e' + Kp e = 0``, so a reference that starts at the present
state is tracked with zero error.

**Contact- and torque-aware feedback** (optional, :class:`TrackingLimits`, with the controller's
:class:`lcw.model.PhysicalLimits`). At a given state the whole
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

The scaled feedback cannot repair a feedforward that itself asks for too much: a reference the plant cannot
follow within the limits (e.g. the plan kept after a failed decision, planned from a state a push has since
moved, or a late impact, past which the reference holds its end velocity and the commanded acceleration
jumps). The torque applied is therefore the **contact-feasible torque nearest the command** (``projection``,
the default): the stance reaction is affine in the hip torques, ``F = F_c + A (u - u_c)`` with
``A = Fv U^-1``, so the seven limits are a convex polygon in the torque plane, and the command
``u_c = u0 + U (v_ff + lambda d)`` is replaced by its Euclidean projection onto it
(:func:`lcw.kernels.contact.feasible_torque`, one compiled kernel for both forms of the law). On the torque
box alone this is the hip actuators' saturation ``u_j = clip(u_j, -u_max, u_max)``; with the contact's rows
the legs fall behind the reference instead of the stance foot slipping. When no torque of the box keeps the
contact, the box stays hard and the torque is the nearest among those whose worst contact row is least.
The projection is continuous in the state and does nothing whenever the command is within the limits (the
scaled feedback keeps it there when the feedforward is). Without ``projection`` only the box is applied
(the clip).

**The law object** (:class:`TrackingLaw`): what the RHC hands the simulator between two decisions, the
reference in force tracked this way. It owns both forms of the law: :meth:`TrackingLaw.torque`, the Python
torque on the controller's Pinocchio model (this module's :class:`Tracker`), and
:meth:`TrackingLaw.kernel_args`, the same law on the controller's point-mass model for the compiled
integrator (:func:`lcw.kernels.laws.closed_loop_rhs`). A law on an estimated point-mass model (the adaptive
torso mass of the RHC) has no Pinocchio model; its torque is then the compiled law's, evaluated directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.kernels.contact import feasible_torque
from lcw.kernels.laws import closed_loop
from lcw.kernels.polynomial import reference_state_array
from lcw.model.dynamics import StanceDynamics
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.point_mass import PointMassModel
from lcw.model.walker import Walker
from lcw.planning.reference import Reference


@dataclass(frozen=True)
class TrackingLimits:
    """Margins of the contact- and torque-aware feedback (see the module doc); the bounds themselves are the
    controller's :class:`lcw.model.PhysicalLimits` (u_max, mu).

    Attributes:
        friction_margin: the feedback keeps |F_x| <= (mu - friction_margin) F_y, in [0, mu).
        min_normal_force: the feedback keeps F_y >= this (N), >= 0.
        projection: True (default): the torque applied is the torque nearest the command (N m, Euclidean)
            within u_max and these contact limits (module doc); False: the command saturated at u_max only.
    """

    friction_margin: float = 0.05
    min_normal_force: float = 20.0
    projection: bool = True

    def __post_init__(self) -> None:
        if not isinstance(self.projection, bool):
            raise ControllerError(f"TrackingLimits.projection must be True or False, got {self.projection!r}")
        checks = {
            "friction_margin": self.friction_margin >= 0 and math.isfinite(self.friction_margin),
            "min_normal_force": self.min_normal_force >= 0 and math.isfinite(self.min_normal_force),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(
                    f"TrackingLimits.{name} out of range: {getattr(self, name)!r} "
                    "(0 <= friction_margin < mu, min_normal_force N >= 0)"
                )


@dataclass(frozen=True)
class TrackingSettings:
    """The leg tracking: PD gains of the linearized leg error dynamics, and what the tracking does near the
    limits and past the planned impact.

    Attributes:
        frequency: natural frequency w (rad/s), > 0: Kp = w^2, Kd = 2 zeta w.
        damping: damping ratio zeta, > 0.
        limits: if given, the PD feedback is scaled down so that it keeps the hip torques and the stance
            reaction within the controller's physical limits less these margins, and the torque applied is
            the nearest within them (or the torque saturated at the controller's u_max, without the
            limits' ``projection``) (module doc); None (default) is the plain computed torque.
        end_fade: past the planned impact (an impact that comes late) the reference's end acceleration fades
            to zero with this time constant (s), in [0, inf]: the legs go on at the end velocity, so that the
            swing foot, planned to come down, keeps coming down, and the commanded acceleration (hence the
            torque and the stance force) stays continuous at the planned impact
            (:mod:`lcw.kernels.polynomial`). 0 (default): the end velocity at once, a jump of the commanded
            acceleration by the end acceleration; inf: the reference's own extrapolation at its end
            acceleration, which can lift the swing foot again after a graze. On the default controller a
            10 ms fade walks the +2.5 deg slope and the 12.5 kg torso of the disturbance suite, but 26 of 30
            seeds of 3e-3 rad noise where 0 walks all 30 (docs/disturbance-rejection.md).
    """

    frequency: float = 30.0
    damping: float = 1.0
    limits: TrackingLimits | None = None
    end_fade: float = 0.0

    def __post_init__(self) -> None:
        if not (self.frequency > 0 and math.isfinite(self.frequency)):
            raise ControllerError(f"tracking frequency must be > 0 rad/s, got {self.frequency} rad/s")
        if not (self.damping > 0 and math.isfinite(self.damping)):
            raise ControllerError(f"tracking damping ratio must be > 0, got {self.damping}")
        if not self.end_fade >= 0.0:
            raise ControllerError(f"tracking end_fade must be in [0, inf] s, got {self.end_fade!r} s")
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
    """Computed-torque tracking of a leg reference on the Pinocchio model (own workspace), within the
    physical ``limits`` when the settings ask for it."""

    def __init__(
        self, walker: Walker, settings: TrackingSettings | None = None, limits: PhysicalLimits = LIMITS
    ) -> None:
        lim = None if settings is None else settings.limits
        if lim is not None and not lim.friction_margin < limits.mu:
            raise ControllerError(
                f"TrackingLimits.friction_margin {lim.friction_margin} must be below mu = {limits.mu}"
            )
        self.walker = walker
        self.dynamics = StanceDynamics(walker)
        self.gains = settings or TrackingSettings()
        self.limits = limits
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
        mu = self.limits.mu - lim.friction_margin
        u_max = self.limits.u_max
        u = aff.u0 + aff.U @ v_ff
        f = aff.f0 + aff.Fv @ v_ff
        du = aff.U @ d
        df = aff.Fv @ d
        # rows g_i(v_ff) <= 0 and their change b_i . d along the feedback
        g = np.array(
            [
                u[0] - u_max,
                -u[0] - u_max,
                u[1] - u_max,
                -u[1] - u_max,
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
        """Hip torques u = (u1, u2) (N m) that make z2 track the reference (with limits: the feedback scaled
        to them, and the torque the nearest within them or saturated at u_max; module doc)."""
        if self.gains.limits is None:
            return self.solve(q, dq, self.commanded_acceleration(q, dq, z_ref, dz_ref, ddz_ref))[0]
        g = self.gains
        d = g.kd * (dz_ref - dq[:2]) + g.kp * (z_ref - q[:2])
        aff = self.affine(q, dq)
        lam = self.feedback_scale(aff, ddz_ref, d)
        self.last_scale = lam
        v = ddz_ref + lam * d
        return self.applied(aff.u0 + aff.U @ v, aff.f0 + aff.Fv @ v, aff.Fv @ np.linalg.inv(aff.U))

    def applied(self, u: np.ndarray, f: np.ndarray, A: np.ndarray) -> np.ndarray:
        """The torque applied for the command u (N m) with the stance reaction f (N) and its change per torque
        A (N / (N m)) under it: the nearest within the limits (``projection``), or u saturated at u_max."""
        lim = self.gains.limits
        u_max = self.limits.u_max
        if lim is None or not lim.projection:
            return np.clip(u, -u_max, u_max)
        mu = self.limits.mu - lim.friction_margin
        return np.array(
            feasible_torque(
                float(u[0]),
                float(u[1]),
                float(f[0]),
                float(f[1]),
                float(A[0, 0]),
                float(A[0, 1]),
                float(A[1, 0]),
                float(A[1, 1]),
                float(u_max),
                float(lim.min_normal_force),
                float(mu),
            )
        )


class TrackingLaw:
    """The RHC's law between two decisions: the reference in force, tracked by computed torque (module doc).

    Args:
        reference: the leg reference in force (:class:`lcw.planning.Reference`).
        settings: the tracking settings (gains, limit margins, ``end_fade``).
        limits: the controller's physical limits (for the feedback scaling).
        tracker: the Python tracker on the controller's Pinocchio model, or None for a law on an estimated
            point-mass model, which has none (its torque is then the compiled law's).
        model: the controller's point-mass model for the compiled form, or None (no compiled form: the
            controller's walker is not a point-mass walker).
    """

    accuracy_factor = 0.1
    """The compiled integrator holds its local error below 0.1 (atol + rtol |y|): DOP853 (the SciPy path)
    delivers far less error than its tolerances on this system; measured over a 2-step RHC walk at
    rtol = atol = 1e-10 against a 1e-13 solution, DOP853 is off by 1.1e-10 (samples) and 5e-13 (pre-impact
    states), 5(4) at 1e-10 by 2.9e-9 and 5e-11, at 1e-11 by 1.1e-10 and 5e-12: the factor 0.1 makes the two
    paths equally accurate (docs/concepts/simulator.md)."""

    def __init__(
        self,
        reference: Reference,
        settings: TrackingSettings,
        limits: PhysicalLimits,
        tracker: Tracker | None,
        model: PointMassModel | None,
    ) -> None:
        if tracker is None and model is None:
            raise ControllerError("a TrackingLaw needs a Pinocchio tracker or a point-mass model (or both)")
        self.reference = reference
        self.settings = settings
        self.limits = limits
        self.tracker = tracker
        self.model = model
        self._args: tuple | None = None
        self._end_legs: np.ndarray | None = None

    def reference_state(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z2, dz2, ddz2) the legs track at t: the reference, and past its end its continuation with the end
        acceleration faded (``end_fade``)."""
        ref = self.reference
        return reference_state_array(
            ref.coefficients, ref.t0, ref.eta, float(self.settings.end_fade), float(t)
        )

    def end_legs(self) -> np.ndarray:
        """(q1, q2) of the reference at its end (rad): the legs at the planned impact (evaluated once per
        law: an engine asks for it at every tick)."""
        if self._end_legs is None:
            self._end_legs = self.reference.evaluate(self.reference.t_end)[0]
        return self._end_legs

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """The hip torques u (N m) at (t, q, dq)."""
        if (
            self.tracker is None
        ):  # only the compiled form exists: evaluate it (the plant's entry is irrelevant)
            args = self.kernel_args()
            assert args is not None  # a law without a tracker has a point-mass model (constructor)
            C, L = args
            x = np.concatenate([np.asarray(q, float), np.asarray(dq, float)])
            return closed_loop(C, C, L, float(t), x)[1]
        z, v, a = self.reference_state(t)
        return self.tracker.torque(q, dq, z, v, a)

    def kernel_args(self) -> tuple | None:
        """``(controller model args, (coefficients, t0, eta, kp, kd, fade, limited, u_max,
        mu - friction_margin, min_normal_force, projection))`` for :func:`lcw.kernels.laws.closed_loop_rhs`
        (the limits 0 and no projection when not limited), or None without a point-mass model."""
        if self.model is None:
            return None
        if self._args is None:
            g, ref, lim = self.settings, self.reference, self.settings.limits
            if lim is not None:
                limited = (
                    True,
                    float(self.limits.u_max),
                    float(self.limits.mu) - float(lim.friction_margin),
                    float(lim.min_normal_force),
                    bool(lim.projection),
                )
            else:
                limited = (False, 0.0, 0.0, 0.0, False)
            coefficients = np.ascontiguousarray(ref.coefficients, dtype=float)
            self._args = (
                self.model.args,
                (
                    coefficients,
                    float(ref.t0),
                    float(ref.eta),
                    float(g.kp),
                    float(g.kd),
                    float(g.end_fade),
                    *limited,
                ),
            )
        return self._args
