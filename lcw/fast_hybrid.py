"""Compiled (Numba) integration of one single-support segment of the closed loop, for :func:`lcw.hybrid.simulate`.

Between two decisions the RHC's closed loop is "plant of eq. (1) + computed-torque tracking of a polynomial leg
reference on the controller's model" (:mod:`lcw.tracking`, :mod:`lcw.reference`). From Python every
right-hand side costs tens of microseconds (reference polynomial, two Pinocchio calls, a 3x3 solve); the
arithmetic is a few hundred flops. This module integrates a whole segment in one compiled call.

The closed loop, both models being point-mass models (:class:`lcw.compiled.PointMassModel`; the plant's and the
controller's may differ, e.g. a wrong torso mass):

- reference: ``z2_ref(t) = sum_k C[:, k] s^k`` with ``s = (t - t0) / eta`` (:class:`lcw.reference.Reference`),
  continued after ``t0 + eta`` with the end acceleration (or, ``hold_end_velocity``, the end velocity);
- tracking (eq. 11 + eq. 1 on the controller's model): ``v = ddz_ref + Kd (dz_ref - dz2) + Kp (z_ref - z2)``,
  ``Q = h_c + M_c[:, :2] v``, ``ddq3 = -a.Q / a.M_c[:, 2]`` (a = (1, 1, 1)), ``u = (Q + M_c[:, 2] ddq3)[:2]``;
  with limits (:class:`lcw.tracking.TrackingLimits`) the PD part d of v is scaled by the lambda of
  :meth:`lcw.tracking.Tracker.feedback_scale`: on the controller's model u and the stance reaction are
  affine in v (``ddq3 = c0 + c.v``, ``u = u0 + U v``, ``F = f0 + Fv v``, :meth:`lcw.tracking.Tracker.affine`),
  the seven limits are rows ``g_i(v) <= 0``, and with ``b_i = dg_i/dv``
  ``lambda = min(1, min_i {max(0, -g_i(v_ff)) / (b_i . d) : b_i . d > 0})``, ``v = v_ff + lambda d``;
- plant (eq. 1): ``M_p ddq = S u - h_p`` with ``S = [[1, 0], [0, 1], [-1, -1]]``; the stance reaction (eq. 2) is
  ``F = h_F + M_F ddq``.

The HZD baseline's closed loop (:class:`HZDLaw`, :class:`lcw.hzd.HZDController`, Grizzle, Abba & Plestan
2001) is the other law: outputs ``y = (q3 - q3_d, q1 + q2 - o(q1))``, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` on
the controller's model with v from the Bhat-Bernstein finite-time stabilizer, then the same plant. The kernels
take either law; which one is decided by the type of its kernel arguments (:func:`_closed_loop`), so each law
has its own compiled (and cached) specialization of the integrator.

Here ``h = N + G`` and ``M`` are the rows of the point-mass inverse dynamics (the d'Alembert sums of
:mod:`lcw.compiled`) split into their value at ``ddq = 0`` and their (constant in ddq) Jacobian.

Integrator: the embedded Runge-Kutta pair 5(4) of Dormand & Prince (J. Comput. Appl. Math. 6, 1980, the
"RK5(4)7M" tableau), first-same-as-last, local extrapolation (the 5th-order solution is propagated), error
norm ``sqrt(mean((err_i / (atol + rtol max(|y_i|, |y_new_i|)))^2)) <= 1``, step factor
``0.9 err^(-1/5)`` within [0.2, 10] (no growth just after a rejection), starting step by the heuristic of
Hairer, Norsett & Wanner (Solving ODEs I, sec. II.4).
Events (the same as :func:`lcw.hybrid.simulate`'s SciPy path): a sign change of the event function between
the ends of an accepted step (``g <= 0 <= g_new`` upward, ``g >= 0 >= g_new`` downward) is located by the
Illinois variant of regula falsi on the length of a partial step re-taken from the accepted step's start,
so the event state is a genuine 5th-order Runge-Kutta state, on the event surface to rounding. The sample
states of the simulator's grid are partial steps the same way. No dense-output formula is used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction as Fr

import numpy as np

from lcw.compiled import AVAILABLE, PointMassModel, njit
from lcw.errors import ControllerError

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
    Fr(5179, 57600), Fr(0), Fr(7571, 16695), Fr(393, 640), Fr(-92097, 339200), Fr(187, 2100), Fr(1, 40)
)  # fmt: skip
"""Weights of the embedded 4th-order solution (error estimate)."""

_C = np.array([float(c) for c in TABLEAU_C])
_A = np.zeros((7, 7))
for _i, _row in enumerate(TABLEAU_A):
    for _j, _a in enumerate(_row):
        _A[_i, _j] = float(_a)
_B5 = np.array([float(b) for b in TABLEAU_B5])
_E = np.array([float(b5 - b4) for b5, b4 in zip(TABLEAU_B5, TABLEAU_B4, strict=True)])

ACCURACY_FACTOR = 0.1
"""The local error is held below ACCURACY_FACTOR (atol + rtol |y|) for the simulator's rtol, atol. DOP853 (the
SciPy path) delivers far less error than its tolerances on this system; measured over a 2-step RHC walk at
rtol = atol = 1e-10 against a 1e-13 solution, DOP853 is off by 1.1e-10 (samples) and 5e-13 (pre-impact
states), 5(4) at 1e-10 by 2.9e-9 and 5e-11, at 1e-11 by 1.1e-10 and 5e-12: the factor 0.1 makes the two paths
equally accurate (notes/fast_simulation.md)."""

HZD_ACCURACY_FACTOR = 3e-4
"""The accuracy factor for an :class:`HZDLaw` (instead of :data:`ACCURACY_FACTOR`). The finite-time stabilizer's
fractional powers (``|eps dy|^0.9``, ``|phi|^0.82``, only Hoelder continuous at 0) give the closed loop large
high derivatives as the outputs converge, and 5(4) falls behind DOP853 there: over 3 HZD steps at rtol = atol
= 1e-10 against a 1e-13 DOP853 solution (which a 1e-14 compiled one meets to 5e-12), DOP853 is off by 1e-10 in
the post-impact states, 5(4) with the factor 0.1 by 1e-8, 1e-3 by 2.7e-10, 3e-4 by 1.0e-10 (1.1e-10 s in the
step durations; 2.6e-10 in the samples, where DOP853's dense output is off by 1.6e-8), at ~2.7x the steps
of 0.1 (notes/hzd_compiled.md)."""


def accuracy_factor(law: TrackingLaw | HZDLaw) -> float:
    """The factor on the simulator's rtol and atol for the local error of the steps under ``law``:
    :data:`HZD_ACCURACY_FACTOR` for an :class:`HZDLaw`, :data:`ACCURACY_FACTOR` otherwise."""
    return HZD_ACCURACY_FACTOR if isinstance(law, HZDLaw) else ACCURACY_FACTOR


SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
"""Step-size control: new step = old step * clip(SAFETY err^(-1/5), MIN_FACTOR, MAX_FACTOR)."""

ENDED_BY = (None, "impact", "hip", "torso")
"""What ended a segment, by the kernel's code (0: the segment's end time)."""


# ------------------------------------------------------------------------------------------ the law
LIMIT_FIELDS = ("u_max", "mu", "friction_margin", "min_normal_force")
"""The :class:`TrackingLaw` fields of the feedback limits (the attributes of :class:`lcw.tracking.TrackingLimits`)."""


def limit_fields(limits: object | None) -> dict[str, float]:
    """The keyword arguments of :class:`TrackingLaw` for a limits object with the attributes
    :data:`LIMIT_FIELDS` (a :class:`lcw.tracking.TrackingLimits`); {} for None (no limits)."""
    return {} if limits is None else {name: float(getattr(limits, name)) for name in LIMIT_FIELDS}


@dataclass(frozen=True)
class TrackingLaw:
    """Computed-torque tracking of a polynomial leg reference (:mod:`lcw.tracking`), compiled.

    Attributes:
        coefficients: (2, K) the reference of (q1, q2) in powers of ``s = (t - t0) / eta`` (rad), as
            :attr:`lcw.reference.Reference.coefficients`.
        t0: start of the reference (s, absolute time); eta: its length (s), > 0.
        kp: PD stiffness Kp (1/s^2), kd: PD damping Kd (1/s), both >= 0.
        model: the controller's point-mass model (:func:`lcw.compiled.compiled_model` of its walker).
        hold_end_velocity: after ``t0 + eta`` the reference keeps its end velocity (zero acceleration)
            instead of its end acceleration.
        u_max, mu, friction_margin, min_normal_force: the limits of the feedback scaling
            (:class:`lcw.tracking.TrackingLimits`): hip torque bound |u_j| (N m, > 0), friction coefficient
            (> 0), friction margin (in [0, mu)), least normal force (N, >= 0); all four None (default): no
            limits, the plain computed torque. Either all four are given or none.
    """

    coefficients: np.ndarray
    t0: float
    eta: float
    kp: float
    kd: float
    model: PointMassModel
    hold_end_velocity: bool = False
    u_max: float | None = None
    mu: float | None = None
    friction_margin: float | None = None
    min_normal_force: float | None = None

    def __post_init__(self) -> None:
        c = np.ascontiguousarray(self.coefficients, dtype=float)
        if c.ndim != 2 or c.shape[0] != 2 or c.shape[1] < 1 or not np.all(np.isfinite(c)):
            raise ControllerError(
                f"TrackingLaw.coefficients must be a finite (2, K) array, got shape {c.shape}"
            )
        object.__setattr__(self, "coefficients", c)
        checks = {
            "t0": math.isfinite(self.t0),
            "eta": self.eta > 0 and math.isfinite(self.eta),
            "kp": self.kp >= 0 and math.isfinite(self.kp),
            "kd": self.kd >= 0 and math.isfinite(self.kd),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(
                    f"TrackingLaw.{name} out of range: {getattr(self, name)!r} (t0 s finite, eta s > 0, "
                    "kp 1/s^2 >= 0, kd 1/s >= 0)"
                )
        if not isinstance(self.model, PointMassModel):
            raise ControllerError(
                f"TrackingLaw.model must be a lcw.compiled.PointMassModel, got {self.model!r}"
            )
        limits = (self.u_max, self.mu, self.friction_margin, self.min_normal_force)
        if all(v is None for v in limits):
            return
        if any(v is None for v in limits):
            raise ControllerError(
                "TrackingLaw limits: give all of u_max, mu, friction_margin, min_normal_force or none, got "
                f"u_max={self.u_max!r} N m, mu={self.mu!r}, friction_margin={self.friction_margin!r}, "
                f"min_normal_force={self.min_normal_force!r} N"
            )
        u_max, mu, margin, f_min = (float(v) for v in limits)
        checks = {
            "u_max": u_max > 0 and math.isfinite(u_max),
            "mu": mu > 0 and math.isfinite(mu),
            "friction_margin": 0 <= margin < mu,
            "min_normal_force": f_min >= 0 and math.isfinite(f_min),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(
                    f"TrackingLaw.{name} out of range: {getattr(self, name)!r} (u_max N m > 0, mu > 0, "
                    "0 <= friction_margin < mu, min_normal_force N >= 0)"
                )

    @property
    def limited(self) -> bool:
        """True if the feedback is scaled to limits (u_max, mu, friction_margin, min_normal_force given)."""
        return self.u_max is not None

    def kernel_args(self) -> tuple:
        """The law as the kernels take it: (controller model (:func:`model_args`), (coefficients, t0, eta, kp,
        kd, hold, limited, u_max, mu - friction_margin, min_normal_force)) (the limits 0 when not limited)."""
        if self.limited:
            lim = (
                True,
                float(self.u_max),
                float(self.mu) - float(self.friction_margin),
                float(self.min_normal_force),
            )
        else:
            lim = (False, 0.0, 0.0, 0.0)
        return (
            model_args(self.model),
            (self.coefficients, float(self.t0), float(self.eta), float(self.kp), float(self.kd),
             bool(self.hold_end_velocity), *lim),
        )  # fmt: skip


@dataclass(frozen=True)
class HZDLaw:
    """The output-zeroing law of :class:`lcw.hzd.HZDController` (Grizzle, Abba & Plestan 2001), compiled.

    A static state feedback: outputs ``y = (q3 - torso_angle, q1 + q2 - o(q1))`` with the swing-leg offset
    ``o(q1) = -2 theta k s^n (1 - s)``, ``s = (q1 + theta) / (2 theta)``; input-output linearization
    ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` on the controller's model; v from the Bhat-Bernstein finite-time
    stabilizer per output (:func:`lcw.hzd.bhat_bernstein`).

    Attributes:
        model: the controller's point-mass model (:func:`lcw.compiled.compiled_model` of its walker).
        torso_angle: q3_d (rad), |q3_d| < pi/2; step_angle: theta (rad), in (0, pi/2).
        approach: k of the offset (dimensionless), in [0, 1); offset_power: n of the offset (integer >= 2).
        alpha: stabilizer exponent, in (0, 1); epsilon: its time scale (s), > 0.
        torque_limit: saturation of |u_i| (N m), > 0, or None (default) for none.
    """

    model: PointMassModel
    torso_angle: float
    step_angle: float
    approach: float
    alpha: float
    epsilon: float
    torque_limit: float | None = None
    offset_power: int = 4

    def __post_init__(self) -> None:
        if not isinstance(self.model, PointMassModel):
            raise ControllerError(f"HZDLaw.model must be a lcw.compiled.PointMassModel, got {self.model!r}")
        checks = {
            "torso_angle": math.isfinite(self.torso_angle) and abs(self.torso_angle) < math.pi / 2,
            "step_angle": math.isfinite(self.step_angle) and 0.0 < self.step_angle < math.pi / 2,
            "approach": math.isfinite(self.approach) and 0.0 <= self.approach < 1.0,
            "alpha": 0.0 < self.alpha < 1.0,
            "epsilon": math.isfinite(self.epsilon) and self.epsilon > 0.0,
            "torque_limit": self.torque_limit is None
            or (self.torque_limit > 0.0 and math.isfinite(self.torque_limit)),
            "offset_power": isinstance(self.offset_power, int) and self.offset_power >= 2,
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(
                    f"HZDLaw.{name} out of range: {getattr(self, name)!r} (torso_angle rad in (-pi/2, pi/2), "
                    "step_angle rad in (0, pi/2), approach in [0, 1), alpha in (0, 1), epsilon s > 0, "
                    "torque_limit N m > 0 or None, offset_power integer >= 2)"
                )

    def kernel_args(self) -> tuple:
        """The law as the kernels take it: (controller model (:func:`model_args`), (torso_angle, step_angle,
        approach, alpha, epsilon, limited, torque_limit (0 if none), offset_power as a float))."""
        limited = self.torque_limit is not None
        return (
            model_args(self.model),
            (float(self.torso_angle), float(self.step_angle), float(self.approach), float(self.alpha),
             float(self.epsilon), limited, float(self.torque_limit) if limited else 0.0,
             float(self.offset_power)),
        )  # fmt: skip


_MODEL_ARGS: dict[int, tuple[PointMassModel, tuple[float, ...]]] = {}


def model_args(model: PointMassModel) -> tuple[float, ...]:
    """A point-mass model as the kernels take it, 11 numbers: the upper triangle (W00, W01, W02, W11, W12,
    W22) of ``W = L^T diag(m) L`` (kg m^2), ``G = L^T m`` (kg m), the total mass (kg) and g (m/s^2)
    (:func:`_rows`). Remembered per model object (the models are frozen)."""
    hit = _MODEL_ARGS.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    m = np.asarray(model.mass, dtype=float)
    L = np.asarray(model.lever, dtype=float)
    W = L.T @ (m[:, None] * L)
    G = L.T @ m
    args = tuple(float(v) for v in (*W[np.triu_indices(3)], *G, np.sum(m), model.g))
    if len(_MODEL_ARGS) > 64:
        _MODEL_ARGS.clear()
    _MODEL_ARGS[id(model)] = (model, args)
    return args


# ------------------------------------------------------------------------------------------ kernels
@njit(cache=True, error_model="numpy", inline="always")
def _angles(x):  # noqa: ANN001, ANN201
    """(s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12) of the state x: s_k, c_k = sin q_k, cos q_k and
    c_kj, s_kj = cos(q_k - q_j), sin(q_k - q_j) by the difference formulas (the arguments of :func:`_rows`)."""
    s0 = math.sin(x[0])
    s1 = math.sin(x[1])
    s2 = math.sin(x[2])
    c0 = math.cos(x[0])
    c1 = math.cos(x[1])
    c2 = math.cos(x[2])
    return (
        s0, s1, s2, c0, c1, c2,
        c0 * c1 + s0 * s1, s0 * c1 - c0 * s1, c0 * c2 + s0 * s2, s0 * c2 - c0 * s2, c1 * c2 + s1 * s2,
        s1 * c2 - c1 * s2,
    )  # fmt: skip


@njit(cache=True, error_model="numpy", inline="always")
def _adjugate(a, b, cc, d, e, ff):  # noqa: ANN001, ANN201
    """The upper triangle (A00, A01, A02, A11, A12, A22) of the adjugate of the symmetric 3x3 matrix with upper
    triangle (a, b, cc, d, e, ff), and its determinant: ``M^-1 = A / det``."""
    A00 = d * ff - e * e
    A01 = cc * e - b * ff
    A02 = b * e - cc * d
    return A00, A01, A02, a * ff - cc * cc, b * cc - a * e, a * d - b * b, a * A00 + b * A01 + cc * A02


@njit(cache=True, error_model="numpy", inline="always")
def _rows(P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2):  # noqa: ANN001, ANN201
    """The rows (M ddq + N + G, F_x, F_y) of the point-mass inverse dynamics (eqs. 1-2, stance foot at rest)
    of the model P (:func:`model_args`) as ``h + M ddq``: returns the upper triangle of M(q)
    (M00, M01, M02, M11, M12, M22) and h = N + G (h0, h1, h2) and the reaction at ddq = 0 (hx, hy).
    s_k, c_k: sin q_k, cos q_k; c_kj, s_kj: cos(q_k - q_j), sin(q_k - q_j); v_k = dq_k.

    With ``W = L^T diag(m) L`` and ``G = L^T m`` the d'Alembert sums of :mod:`lcw.compiled` reduce to
    ``M_kj = W_kj cos(q_k - q_j)``, ``h_k = sum_j W_kj sin(q_k - q_j) dq_j^2 - g G_k sin q_k`` and
    ``F = sum_k G_k (e'(q_k) ddq_k - e(q_k) dq_k^2) + mtot g e_y`` (e = (sin, cos), e' = (cos, -sin)); the
    reaction's ddq part is added by the caller."""
    W00, W01, W02, W11, W12, W22, G0, G1, G2, mtot, g = P
    a0 = v0 * v0
    a1 = v1 * v1
    a2 = v2 * v2
    h0 = W01 * s01 * a1 + W02 * s02 * a2 - g * G0 * s0
    h1 = -W01 * s01 * a0 + W12 * s12 * a2 - g * G1 * s1
    h2 = -W02 * s02 * a0 - W12 * s12 * a1 - g * G2 * s2
    hx = -(G0 * s0 * a0 + G1 * s1 * a1 + G2 * s2 * a2)
    hy = mtot * g - (G0 * c0 * a0 + G1 * c1 * a1 + G2 * c2 * a2)
    return W00, W01 * c01, W02 * c02, W11, W12 * c12, W22, h0, h1, h2, hx, hy


@njit(cache=True, error_model="numpy", inline="always")
def _limit_row(scale, gi, bi):  # noqa: ANN001, ANN201
    """One row of lambda = min(1, min_i {max(0, -g_i) / b_i : b_i > 0}) (as Python's min / max take them)."""
    if bi > 0.0:
        r = -gi
        if not (r > 0.0):
            r = 0.0
        r = r / bi
        if r < scale:
            return r
    return scale


@njit(cache=True, error_model="numpy")
def _tracking_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN201
    """Right-hand side of the closed loop at (t, x) under a :class:`TrackingLaw`: dx = (dq, ddq); out = (u1,
    u2) (N m), the stance reaction (F_x, F_y) (N) and the feedback scale lambda (1 without limits) (see the
    module doc). All in scalars: no arrays are allocated or passed on."""
    coef, t0, eta, kp, kd, hold, limited, u_max, mu, f_min = L
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = _angles(x)
    v0 = x[3]
    v1 = x[4]
    v2 = x[5]
    # the reference (Horner for the polynomial in s and its two derivatives), continued after t0 + eta
    t_end = t0 + eta
    s = ((t if t <= t_end else t_end) - t0) / eta
    z0 = d10 = d20 = z1 = d11 = d21 = 0.0
    for k in range(coef.shape[1] - 1, -1, -1):
        d20 = d20 * s + 2.0 * d10
        d10 = d10 * s + z0
        z0 = z0 * s + coef[0, k]
        d21 = d21 * s + 2.0 * d11
        d11 = d11 * s + z1
        z1 = z1 * s + coef[1, k]
    r0 = d10 / eta
    r1 = d11 / eta
    a0 = d20 / (eta * eta)
    a1 = d21 / (eta * eta)
    if t > t_end:
        dt = t - t_end
        if hold:
            z0 += r0 * dt
            z1 += r1 * dt
            a0 = 0.0
            a1 = 0.0
        else:
            z0 += r0 * dt + 0.5 * a0 * dt * dt
            z1 += r1 * dt + 0.5 * a1 * dt * dt
            r0 += a0 * dt
            r1 += a1 * dt
    M00, M01, M02, M11, M12, M22, h0, h1, h2, hx, hy = _rows(
        Cm, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    lam = 1.0
    if not limited:
        # computed torque on the controller's model (lcw.tracking.Tracker.solve)
        w0 = a0 + kd * (r0 - v0) + kp * (z0 - x[0])
        w1 = a1 + kd * (r1 - v1) + kp * (z1 - x[1])
        Q0 = h0 + M00 * w0 + M01 * w1
        Q1 = h1 + M01 * w0 + M11 * w1
        Q2 = h2 + M02 * w0 + M12 * w1
        ddq3 = -(Q0 + Q1 + Q2) / (M02 + M12 + M22)
        u0 = Q0 + M02 * ddq3
        u1 = Q1 + M12 * ddq3
    else:
        # the feedback scaled to the limits (lcw.tracking.Tracker.affine, feedback_scale, torque): the PD part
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
        lam = _limit_row(lam, uf0 - u_max, du0)
        lam = _limit_row(lam, -uf0 - u_max, -du0)
        lam = _limit_row(lam, uf1 - u_max, du1)
        lam = _limit_row(lam, -uf1 - u_max, -du1)
        lam = _limit_row(lam, f_min - ffy, -dfy)
        lam = _limit_row(lam, ffx - mu * ffy, dfx - mu * dfy)
        lam = _limit_row(lam, -ffx - mu * ffy, -dfx - mu * dfy)
        w0 = a0 + lam * d0
        w1 = a1 + lam * d1
        u0 = p0 + (U00 * w0 + U01 * w1)
        u1 = p1 + (U10 * w0 + U11 * w1)
    # the plant: M ddq = S u - h
    _plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out)
    out[4] = lam


@njit(cache=True, error_model="numpy", inline="always")
def _plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out):  # noqa: ANN001, ANN201
    """The plant's part of a closed-loop right-hand side (of :func:`_tracking_loop` and :func:`_hzd_loop`):
    ``M_p ddq = S u - h_p`` (eq. 1) by the adjugate, dx = (dq, ddq), out[:4] = (u1, u2,
    F_x, F_y) with the stance reaction ``F = h_F + M_F ddq`` (eq. 2)."""
    a, b, cc, d, e, ff, h0, h1, h2, hx, hy = _rows(
        P, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    b0 = u0 - h0
    b1 = u1 - h1
    b2 = -u0 - u1 - h2
    A00, A01, A02, A11, A12, A22, det = _adjugate(a, b, cc, d, e, ff)
    dd0 = (A00 * b0 + A01 * b1 + A02 * b2) / det
    dd1 = (A01 * b0 + A11 * b1 + A12 * b2) / det
    dd2 = (A02 * b0 + A12 * b1 + A22 * b2) / det
    G0 = P[6]
    G1 = P[7]
    G2 = P[8]
    out[0] = u0
    out[1] = u1
    out[2] = hx + G0 * c0 * dd0 + G1 * c1 * dd1 + G2 * c2 * dd2
    out[3] = hy - G0 * s0 * dd0 - G1 * s1 * dd1 - G2 * s2 * dd2
    dx[0] = v0
    dx[1] = v1
    dx[2] = v2
    dx[3] = dd0
    dx[4] = dd1
    dx[5] = dd2


@njit(cache=True, error_model="numpy", inline="always")
def _bhat_bernstein(y, dy, alpha, eps):  # noqa: ANN001, ANN201
    """v(y, dy) of the Bhat-Bernstein finite-time stabilizer (:func:`lcw.hzd.bhat_bernstein`, the same
    operations): ``phi = y + sgn(x2)|x2|^(2-a)/(2-a)``, ``v = (-sgn(x2)|x2|^a - sgn(phi)|phi|^(a/(2-a))) / eps^2``
    with x2 = eps dy."""
    x2 = eps * dy
    phi = y + math.copysign(abs(x2) ** (2.0 - alpha), x2) / (2.0 - alpha)
    psi = -math.copysign(abs(x2) ** alpha, x2) - math.copysign(abs(phi) ** (alpha / (2.0 - alpha)), phi)
    return psi / eps**2


@njit(cache=True, error_model="numpy")
def _hzd_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN201
    """Right-hand side of the closed loop at (t, x) under an :class:`HZDLaw` (the output-zeroing controller
    of :class:`lcw.hzd.HZDController`, time-invariant): dx = (dq, ddq); out = (u1, u2) (N m), the stance
    reaction (F_x, F_y) (N), 1.0. On the controller's model Cm (rows of :func:`_rows`, ``h = N + G``):
    ``L_g L_f h = H M^-1 S``, ``L_f^2 h = dH/dt dq - H M^-1 h`` with ``H = [[0, 0, 1], [1 - o', 1, 0]]``,
    ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` with v from the Bhat-Bernstein stabilizer per output, clipped to
    the torque limit if there is one; then the plant (:func:`_plant_rhs`)."""
    q3d, th, k, alpha, eps, limited, u_lim, n = L
    s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12 = _angles(x)
    v0 = x[3]
    v1 = x[4]
    v2 = x[5]
    # the outputs y = (q3 - q3d, q1 + q2 - o(q1)), dy = H dq, with o, o', o'' as lcw.hzd.HZDController.offset
    w = 2.0 * th
    s = (x[0] + th) / w
    o = -w * k * s**n * (1.0 - s)
    do = -k * (n * s ** (n - 1.0) * (1.0 - s) - s**n)
    ddo = -(k / w) * (n * (n - 1.0) * s ** (n - 2.0) * (1.0 - s) - 2.0 * n * s ** (n - 1.0))
    e1 = 1.0 - do
    w0 = _bhat_bernstein(x[2] - q3d, v2, alpha, eps)
    w1 = _bhat_bernstein(x[0] + x[1] - o, e1 * v0 + v1, alpha, eps)
    # M^-1 S and M^-1 h on the controller's model, by the adjugate of the symmetric 3x3 M
    a, b, cc, d, e, ff, h0, h1, h2, _hx, _hy = _rows(
        Cm, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2
    )
    A00, A01, A02, A11, A12, A22, det = _adjugate(a, b, cc, d, e, ff)
    X00 = (A00 - A02) / det  # M^-1 S, column 0 = M^-1 (1, 0, -1)
    X10 = (A01 - A12) / det
    X20 = (A02 - A22) / det
    X01 = (A01 - A02) / det  # column 1 = M^-1 (0, 1, -1)
    X11 = (A11 - A12) / det
    X21 = (A12 - A22) / det
    m0 = (A00 * h0 + A01 * h1 + A02 * h2) / det  # M^-1 h
    m1 = (A01 * h0 + A11 * h1 + A12 * h2) / det
    m2 = (A02 * h0 + A12 * h1 + A22 * h2) / det
    # u = (L_g L_f h)^-1 (v - L_f^2 h), by Cramer's rule on the 2x2 decoupling matrix
    D00 = X20
    D01 = X21
    D10 = e1 * X00 + X10
    D11 = e1 * X01 + X11
    r0 = w0 + m2
    r1 = w1 - (-ddo * v0 * v0 - (e1 * m0 + m1))
    dg = D00 * D11 - D01 * D10
    u0 = (D11 * r0 - D01 * r1) / dg
    u1 = (D00 * r1 - D10 * r0) / dg
    if limited:
        u0 = min(max(u0, -u_lim), u_lim)
        u1 = min(max(u1, -u_lim), u_lim)
    _plant_rhs(P, u0, u1, s0, s1, s2, c0, c1, c2, c01, s01, c02, s02, c12, s12, v0, v1, v2, dx, out)
    out[4] = 1.0


def _closed_loop(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN201
    """The closed-loop right-hand side at (t, x) for the law L (:meth:`TrackingLaw.kernel_args` or
    :meth:`HZDLaw.kernel_args`): :func:`_tracking_loop` if L starts with the reference's coefficient array,
    else :func:`_hzd_loop`. Compiled, the choice is made on L's type (``numba.extending.overload``), so every
    kernel calling this is specialized (and cached) per law."""
    if isinstance(L[0], np.ndarray):
        _tracking_loop(P, Cm, L, t, x, dx, out)
    else:
        _hzd_loop(P, Cm, L, t, x, dx, out)


if AVAILABLE:
    from numba import types
    from numba.extending import overload

    @overload(_closed_loop, jit_options={"cache": True, "error_model": "numpy"})
    def _closed_loop_typed(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN202
        if isinstance(L, types.BaseTuple) and isinstance(L.types[0], types.Array):

            def tracking(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN202
                _tracking_loop(P, Cm, L, t, x, dx, out)

            return tracking

        def hzd(P, Cm, L, t, x, dx, out):  # noqa: ANN001, ANN202
            _hzd_loop(P, Cm, L, t, x, dx, out)

        return hzd


@njit(cache=True, error_model="numpy")
def _stages(P, Cm, L, t, y, h, K, ytmp, y5, ws):  # noqa: ANN001, ANN201
    """Stages 2..6 of one Dormand-Prince step of length h from (t, y), K[0] = f(t, y) given; y5 = the
    5th-order solution at t + h. Returns the number of right-hand side evaluations (5)."""
    for st in range(1, 6):
        for i in range(6):
            acc = 0.0
            for j in range(st):
                acc += _A[st, j] * K[j, i]
            ytmp[i] = y[i] + h * acc
        _closed_loop(P, Cm, L, t + _C[st] * h, ytmp, K[st], ws)
    for i in range(6):
        acc = 0.0
        for j in range(6):
            acc += _B5[j] * K[j, i]
        y5[i] = y[i] + h * acc
    return 5


@njit(cache=True, error_model="numpy")
def _error_norm(K, h, y, y5, rtol, atol):  # noqa: ANN001, ANN201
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
def _event_values(y, r, min_hip, out):  # noqa: ANN001, ANN201
    """Guard q1 + q2 (impact: upward), hip height r cos q1 - min_hip (fall: downward), cos q3 (torso below the
    hip: downward)."""
    out[0] = y[0] + y[1]
    out[1] = r * math.cos(y[0]) - min_hip
    out[2] = math.cos(y[2])


@njit(cache=True, error_model="numpy")
def _locate(P, Cm, L, t, y, y5, K, h, which, fa, fb, r, min_hip, Kp, ytmp, ye, ws, gv):  # noqa: ANN001, ANN201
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
        _event_values(ye, r, min_hip, gv)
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
def _initial_step(P, Cm, L, t, y, f0, t_end, rtol, atol, ws):  # noqa: ANN001, ANN201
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
    _closed_loop(P, Cm, L, t + h0, y1, f1, ws)
    d2 = 0.0
    for i in range(6):
        sc = atol + rtol * abs(y[i])
        d2 += ((f1[i] - f0[i]) / sc) ** 2
    d2 = math.sqrt(d2 / 6.0) / h0
    m = max(d1, d2)
    h1 = max(1e-6, 1e-3 * h0) if m <= 1e-15 else (0.01 / m) ** 0.2
    return min(100.0 * h0, h1, t_end - t)


@njit(cache=True, error_model="numpy")
def _put(ts, x, uf, T, X, U, F, n):  # noqa: ANN001, ANN201
    """Sample n: time ts, state x, (u1, u2, F_x, F_y) = uf."""
    T[n] = ts
    X[n, :] = x
    U[n, 0] = uf[0]
    U[n, 1] = uf[1]
    F[n, 0] = uf[2]
    F[n, 1] = uf[3]
    return n + 1


@njit(cache=True, error_model="numpy")
def _store(P, Cm, L, ts, x, T, X, U, F, n, scratch, ws):  # noqa: ANN001, ANN201
    """Sample n: time ts, state x, and the u, F of the closed loop there."""
    _closed_loop(P, Cm, L, ts, x, scratch, ws)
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
    grid_start,  # noqa: ANN001
    dt,  # noqa: ANN001
    last,  # noqa: ANN001
    cap,  # noqa: ANN001
):
    """Integrate the closed loop from (t, x0) to t_end or the first event (see the module doc).

    P, Cm: plant and controller models (:func:`model_args`); L: the law (:meth:`TrackingLaw.kernel_args`).
    h: first step to try (<= 0: choose). Events: the guard counts only after ``t_step + 1e-6`` (the
    step's start) and with q1 > q2; r (m), min_hip (m) of the hip event. Samples: the times
    ``grid_start + j dt`` (as numpy.arange spaces them) after ``last + 1e-12`` and before the segment's end
    ``- 1e-12``, then the end itself; at most ``cap``.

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
    _closed_loop(P, Cm, L, t, y, K[0], ws)
    if h <= 0.0:
        h = _initial_step(P, Cm, L, t, y, K[0], t_end, rtol, atol, ws)
        n_eval += 1
    h_next = h
    _event_values(y, r, min_hip, g_old)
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
        _closed_loop(P, Cm, L, t_new, y5, K[6], ws)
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
        _event_values(y5, r, min_hip, g_new)
        t_stop = t_new
        for which in range(3):
            up = g_old[which] <= 0.0 and g_new[which] >= 0.0
            down = g_old[which] >= 0.0 and g_new[which] <= 0.0
            if not (up if which == 0 else down):
                continue
            tau, ne = _locate(
                P, Cm, L, t, y, y5, K, hs, which, g_old[which], g_new[which], r, min_hip, Kp, ytmp, ye, ws, gv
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
    _closed_loop(P, Cm, L, t, y, K[0], ws)
    for _ in range(n):
        _stages(P, Cm, L, t, y, h, K, ytmp, y5, ws)
        _closed_loop(P, Cm, L, t + h, y5, K[6], ws)
        for i in range(6):
            e = 0.0
            for j in range(7):
                e += _E[j] * K[j, i]
            err[i] = h * e
        t += h
        y[:] = y5
        K[0, :] = K[6, :]
    return y, err


@njit(cache=True, error_model="numpy")
def closed_loop(P, Cm, L, t, x):  # noqa: ANN001, ANN201
    """(dx (6,), u (2,) N m, (F_x, F_y) (2,) N) of the closed loop at (t, x) (for tests and checks)."""
    ws = np.zeros(5)
    dx = np.empty(6)
    _closed_loop(P, Cm, L, t, x, dx, ws)
    return dx, ws[:2].copy(), ws[2:4].copy()


@njit(cache=True, error_model="numpy")
def feedback_scale(P, Cm, L, t, x):  # noqa: ANN001, ANN201
    """The feedback scale lambda in [0, 1] of the closed loop at (t, x) (1 without limits; for tests)."""
    ws = np.zeros(5)
    dx = np.empty(6)
    _closed_loop(P, Cm, L, t, x, dx, ws)
    return ws[4]


# ------------------------------------------------------------------------------------------ Python side
@dataclass(frozen=True)
class SegmentResult:
    """One segment integrated by :func:`integrate_segment`.

    Attributes:
        ok: False if the step size underflowed (the state stopped being integrable) at ``t``.
        t: where the segment ended (s): its end time, or the event time.
        x: the state there (q, dq) (rad, rad/s).
        ended_by: None (end time reached), "impact", "hip" or "torso".
        sample_t, sample_x, sample_u, sample_force: the samples (s; rad and rad/s; N m; N), the last one at t.
        next_step: the step size (s) to try first in the next segment.
        evaluations, accepted, rejected: right-hand side evaluations, accepted and rejected steps.
    """

    ok: bool
    t: float
    x: np.ndarray
    ended_by: str | None
    sample_t: np.ndarray
    sample_x: np.ndarray
    sample_u: np.ndarray
    sample_force: np.ndarray
    next_step: float
    evaluations: int
    accepted: int
    rejected: int


def integrate_segment(
    plant: PointMassModel,
    law: TrackingLaw | HZDLaw,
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
) -> SegmentResult:
    """Integrate the closed loop ``plant`` + ``law`` from (t, x) to t_end or the first event (module doc).

    Args:
        plant: the plant's point-mass model; law: the controller's law in force (tracking or HZD).
        rtol, atol: the simulator's tolerances (relative; rad and rad/s); the step control holds the local
            error below :func:`accuracy_factor` (:data:`ACCURACY_FACTOR`, :data:`HZD_ACCURACY_FACTOR`) times them.
        step_start: start time of the present step (s): the guard counts only after step_start + 1e-6 s.
        min_hip_height: hip height (m) below which the walker has fallen; hip_radius: leg length r (m).
        sample_start, sample_dt, last_sample: the sample grid ``sample_start + j sample_dt`` (s), kept after
            ``last_sample + 1e-12`` and before the segment's end ``- 1e-12``; the end is always sampled.
        first_step: the step size (s) to try first (<= 0: chosen by the starting-step heuristic).
    """
    cap = max(int(math.ceil((t_end - sample_start) / sample_dt)), 0) + 3
    x = np.ascontiguousarray(x, dtype=float)
    C, law_args = law.kernel_args()
    factor = accuracy_factor(law)
    out = integrate_segment_kernel(
        model_args(plant), C, law_args, float(t), float(t_end), x, float(first_step), factor * float(rtol), factor * float(atol),
        float(step_start), float(hip_radius), float(min_hip_height), float(sample_start), float(sample_dt),
        float(last_sample), cap,
    )  # fmt: skip
    status, t_out, x_out, ended, ts, xs, us, fs, h_next, n_eval, n_acc, n_rej = out
    return SegmentResult(
        ok=status == 0,
        t=float(t_out),
        x=x_out,
        ended_by=ENDED_BY[ended],
        sample_t=ts,
        sample_x=xs,
        sample_u=us,
        sample_force=fs,
        next_step=float(h_next),
        evaluations=int(n_eval),
        accepted=int(n_acc),
        rejected=int(n_rej),
    )
