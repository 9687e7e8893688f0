"""Virtual constraints on a periodic orbit's path: the torso and the swing leg as functions of the stance
angle.

Along a walking orbit the stance-leg angle q1 rises monotonically through the step, so the orbit's path in
the configuration space is a curve ``q1 + q2 = s(q1)``, ``q3 = c(q1)`` (:class:`OrbitPath`, polynomials fitted
to the orbit's samples). The outputs

    y = (q3 - c(q1), q1 + q2 - s(q1)),   dy = H(q1) dq,   H = [[-c'(q1), 0, 1], [1 - s'(q1), 1, 0]]

vanish on that path at any walking speed. :class:`PathLaw` zeroes them by input-output linearization on the
controller's eq. (1), as the HZD baseline does with its constant outputs (:mod:`lcw.baselines.hzd`)::

    ddy = H M^-1 (S u - N - G) + dH/dt dq = -w^2 y - 2 w dy,   dH/dt dq = -(c''(q1), s''(q1)) dq1^2

a critically damped error at the natural frequency w. The torso is then held on the orbit's lean whatever
the stance leg's rate, and the swing leg keeps the orbit's clearance and lands at the orbit's step angle
(s = 0 there: the swing foot reaches the ground): the law turns a push's energy into a faster, shorter step
instead of a torso rotation. The torque is whatever the outputs need (optionally saturated). The law has a
compiled form on a point-mass walker (:func:`lcw.kernels.laws.closed_loop_rhs`), so a rescued step is
integrated compiled like the plans' steps.

**Within the contact's limits** (optional: a :class:`lcw.planning.Tracker` whose settings have
:class:`lcw.planning.TrackingLimits`, the RHC's own). The torque splits into the part that keeps the outputs'
rates, ``u_ff = (H M^-1 S)^-1 (H M^-1 (N + G) - dH/dt dq)`` (ddy = 0), and the feedback
``u_fb = (H M^-1 S)^-1 (-w^2 y - 2 w dy)``. At a given state the hip torques and the stance reaction are
affine in the commanded leg acceleration (:meth:`lcw.planning.Tracker.affine`), hence in u, and the
feedback is scaled by the same lambda as the tracking's (:meth:`lcw.planning.Tracker.feedback_scale`): the
largest fraction in [0, 1] that keeps |u_j| <= u_max, F_y >= F_min and |F_x| <= (mu - margin) F_y where
``u_ff`` keeps them. Far from the limits lambda = 1 and the law is the plain one; near them the outputs
converge more slowly instead of the foot slipping. With the limits' ``projection`` the torque applied is then
the contact-feasible torque nearest this command, as the tracking's (:mod:`lcw.planning.tracking`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from numpy.polynomial import Polynomial

from lcw.errors import ControllerError
from lcw.model.point_mass import point_mass_model
from lcw.model.walker import Walker
from lcw.planning.tracking import Tracker


@dataclass(frozen=True)
class OrbitPath:
    """The path of a periodic orbit as functions of the stance angle q1 (module doc).

    Attributes:
        swing: s(q1) = q1 + q2 on the orbit (rad); torso: c(q1) = q3 on the orbit (rad).
        energy: the walker's total energy on the orbit at q1 (J, :meth:`lcw.model.Walker.energy`).
        stance_range: (q1 at the step's start, q1 at its end) of the samples fitted (rad).
        fit_error: largest |fitted - sampled| over the samples and both curves (rad).
    """

    swing: Polynomial
    torso: Polynomial
    energy: Polynomial
    stance_range: tuple[float, float]
    fit_error: float

    @classmethod
    def fit(cls, q: np.ndarray, energy: np.ndarray, degree: int) -> OrbitPath:
        """The path through the orbit's samples ``q`` ((k, 3) rad, in time order over one step) and the energy
        there (``energy``, (k,) J) by least squares polynomials of ``degree`` in q1. Raises
        :class:`lcw.errors.ControllerError` when q1 does not rise through the samples or there are too few."""
        q, energy = np.asarray(q, dtype=float), np.asarray(energy, dtype=float)
        if q.ndim != 2 or q.shape[1] != 3 or len(q) <= degree or energy.shape != (len(q),):
            raise ControllerError(
                f"an orbit path of degree {degree} needs more than {degree} samples: q (k, 3) and energy "
                f"(k,), got {q.shape} and {energy.shape}"
            )
        q1 = q[:, 0]
        if not np.all(np.diff(q1) > 0.0):
            raise ControllerError(
                "the orbit's stance angle q1 must rise through the step to be its path's phase"
            )
        swing = Polynomial.fit(q1, q[:, 0] + q[:, 1], degree)
        torso = Polynomial.fit(q1, q[:, 2], degree)
        err = max(np.max(np.abs(swing(q1) - q[:, 0] - q[:, 1])), np.max(np.abs(torso(q1) - q[:, 2])))
        return cls(
            swing, torso, Polynomial.fit(q1, energy, degree), (float(q1[0]), float(q1[-1])), float(err)
        )

    @classmethod
    def held(cls, q: np.ndarray, retraction: float) -> OrbitPath:
        """The path from the configuration ``q`` (rad) that holds the torso's angle and turns the swing leg
        back towards the vertical at ``retraction`` times the stance leg's rate (0: the swing leg holds its
        angle): q3 = q3(0), q1 + q2 = (q1 + q2)(0) + (1 + retraction)(q1 - q1(0)). Its outputs vanish at
        ``q``; as the stance leg turns on, the swing foot comes down (the hip's height r cos q1 falls while
        the swing leg's reach r cos q2 does not)."""
        q = np.asarray(q, dtype=float)
        a = float(q[0])
        k = 1.0 + float(retraction)
        swing = Polynomial([float(q[0] + q[1]) - k * a, k])
        return cls(swing, Polynomial([float(q[2]), 0.0]), Polynomial([0.0]), (a, a + math.pi / 2), 0.0)

    @functools.cached_property
    def _slopes(self) -> tuple[Polynomial, Polynomial, Polynomial, Polynomial]:
        """(s', c', s'', c''), built once: the law evaluates them at every step of the integrator."""
        return self.swing.deriv(), self.torso.deriv(), self.swing.deriv(2), self.torso.deriv(2)

    def outputs(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(y, dy, H, dH/dt dq) of the module doc at (q, dq) (rad, rad/s, -, rad/s^2)."""
        a, w1 = float(q[0]), float(dq[0])
        d_swing, d_torso, dd_swing, dd_torso = self._slopes
        ds, dc = d_swing(a), d_torso(a)
        H = np.array([[-dc, 0.0, 1.0], [1.0 - ds, 1.0, 0.0]])
        y = np.array([q[2] - self.torso(a), q[0] + q[1] - self.swing(a)])
        curvature = -np.array([dd_torso(a), dd_swing(a)]) * w1 * w1
        return y, H @ dq, H, curvature


class PathLaw:
    """Input-output linearization of the :class:`OrbitPath` outputs on the controller's walker (module doc): a
    static state feedback. It owns both forms of the law: :meth:`torque` on the walker's Pinocchio model, and
    :meth:`kernel_args`, the same law on the walker's point-mass model for the compiled integrator
    (:func:`lcw.kernels.laws.closed_loop_rhs`; None when the walker is not a point-mass walker)."""

    accuracy_factor = 0.1
    """The compiled integrator holds its local error below 0.1 (atol + rtol |y|) under this law, as under the
    RHC's tracking. Measured over 3 steps under the law from the orbit's start pushed by (0.3, 0, 0.6) rad/s,
    at rtol = atol = 1e-10 against a 1e-13 DOP853 solution (the pre-impact states): unsaturated, DOP853 is
    off by 2.5e-11, 5(4) with the factor 1 by 2.8e-11 and 0.1 by 1.1e-11; with the torque saturating at
    95 N m (where the law is only Lipschitz), DOP853 by 4.4e-10, 5(4) with 1 by 3.6e-9, 0.3 by 1.1e-9 and
    0.1 by 2.7e-10 (docs/concepts/simulator.md)."""

    def __init__(
        self,
        walker: Walker,
        path: OrbitPath,
        frequency: float,
        torque_limit: float | None = None,
        contact: Tracker | None = None,
    ) -> None:
        if not (math.isfinite(frequency) and frequency > 0.0):
            raise ControllerError(f"the path law's frequency must be > 0 rad/s, got {frequency}")
        if contact is not None and contact.walker is not walker:
            raise ControllerError("the path law's contact limits must be on its own walker")
        self.walker, self.path = walker, path
        self.frequency, self.torque_limit = float(frequency), torque_limit
        self.contact = contact if contact is not None and contact.gains.limits is not None else None
        self._args: tuple | None = None
        self.last_scale = 1.0
        """The feedback scale lambda of the last :meth:`torque` call (1 without contact limits)."""

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u with ``ddy = -w^2 y - 2 w dy`` (N m), its feedback scaled to the contact's limits if the law has
        them (module doc), saturated at ``torque_limit`` if set."""
        q, dq = np.asarray(q, dtype=float), np.asarray(dq, dtype=float)
        y, dy, H, curvature = self.path.outputs(q, dq)
        w = self.frequency
        gain, drift = self.walker.output_decoupling(H, q, dq)
        if self.contact is None:
            u = np.linalg.solve(gain, -w * w * y - 2.0 * w * dy - curvature - drift)
        else:
            u_ff = np.linalg.solve(gain, -curvature - drift)
            u_fb = np.linalg.solve(gain, -w * w * y - 2.0 * w * dy)
            aff = self.contact.affine(q, dq)
            v_ff, d = np.linalg.solve(aff.U, np.column_stack([u_ff - aff.u0, u_fb])).T
            lam = self.last_scale = self.contact.feedback_scale(aff, v_ff, d)
            u = u_ff + lam * u_fb
            lim = self.contact.gains.limits
            if lim is not None and lim.projection:
                A = aff.Fv @ np.linalg.inv(aff.U)
                u = self.contact.applied(u, aff.f0 + aff.Fv @ (v_ff + lam * d), A)
        if self.torque_limit is not None:
            u = np.clip(u, -self.torque_limit, self.torque_limit)
        return u

    def kernel_args(self) -> tuple | None:
        """``(controller model args, (off, scl, w, limited, torque_limit (0 if none), contact, u_max,
        mu - friction_margin, min_normal_force (the three 0 without contact limits), projection,
        coefficients (6, K)))``
        for :func:`lcw.kernels.laws.closed_loop_rhs`: the rows of ``coefficients`` are s, c, s', c', s'', c''
        of the path (numpy's coefficients, zero-padded), evaluated at ``off + scl q1`` (their common domain
        map); None if the walker is not a point-mass walker."""
        if self._args is None:
            standard = np.array_equal(self.walker.input_matrix(), [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])
            model = point_mass_model(self.walker)[0] if standard else None
            if model is None:
                return None
            path = self.path
            curves = (path.swing, path.torso, *path._slopes)
            off, scl = path.swing.mapparms()
            if any(not np.array_equal(p.mapparms(), (off, scl)) for p in curves):
                return None  # (fitted together, the curves share one domain)
            coefficients = np.zeros((6, max(len(p.coef) for p in curves)))
            for row, p in zip(coefficients, curves, strict=True):
                row[: len(p.coef)] = p.coef
            limit, contact = self.torque_limit, self.contact
            if contact is None or contact.gains.limits is None:
                bounds = (False, 0.0, 0.0, 0.0, False)
            else:
                margins = contact.gains.limits
                bounds = (
                    True,
                    float(contact.limits.u_max),
                    float(contact.limits.mu) - float(margins.friction_margin),
                    float(margins.min_normal_force),
                    bool(margins.projection),
                )
            self._args = (
                model.args,
                (
                    float(off),
                    float(scl),
                    self.frequency,
                    limit is not None,
                    0.0 if limit is None else float(limit),
                    *bounds,
                    coefficients,
                ),
            )
        return self._args
