"""The HZD baseline: the finite-time output-zeroing controller of Grizzle, Abba & Plestan (2001).

The peer a user would pick instead of the RHC, on the same Pinocchio model (coordinates of
:mod:`lcw.model`). Two outputs, as many as inputs (Grizzle et al. 2001, section V)::

    y1 = q3 - q3_d                      (torso held at q3_d = pi/6, leaning forward)
    y2 = q1 + q2                        (swing leg the mirror image of the stance leg)

are driven to zero by input-output linearization, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` with
``L_g L_f h = H M^-1 S`` and ``L_f^2 h = -H M^-1 (N + G)`` from eq. (1) (H = dh/dq, constant), and the
Bhat-Bernstein finite-time stabilizer per output, with ``alpha = 0.9`` and ``epsilon = 0.1`` s::

    phi = y + sgn(eps dy) |eps dy|^(2 - alpha) / (2 - alpha)
    v   = (-sgn(eps dy) |eps dy|^alpha - sgn(phi) |phi|^(alpha / (2 - alpha))) / eps^2

**The switching surface.** The 2001 controller ends a step when the stance leg reaches the step angle,
q1 = theta = pi/8: the telescopic swing leg, retracted through the swing, extends there and touches down. On
the zero dynamics (y = 0) that is exactly where the swing foot reaches the ground ahead of the stance foot:
y2 = 0 keeps the swing leg's full-length end at ground level all through the step, which also means that the
simulator's default guard, the swing foot crossing the ground level downward, would only ever see a graze.
The controller therefore declares its switching surface (:attr:`HZDController.guard`, a
:class:`lcw.sim.StanceAngle` at theta), which both integrators of :mod:`lcw.sim` use. Off the zero dynamics
(after a push, a slope, a wrong model) the foot may be above the ground when q1 reaches theta (the step
then ends when it comes down to ``touchdown_tolerance`` = 1 mm above the ground), or reach the ground ahead of
the stance foot before q1 = theta (the step ends there, an early touchdown); the simulator's checks of the
impact (impulse up, within the friction cone, trailing foot lifting off) are the same as for every controller.
On its periodic orbit the walker steps every 0.828 s at 0.9245 m/s (step length 2 r sin(pi/8)), with a
dominant Poincare multiplier of 0.555 and a peak torque of 149 N m, the numbers of 2001
(docs/concepts/baselines.md).

**Simulation.** The controller hands its law to the simulator (:meth:`HZDController.law`, an
:class:`HZDLaw` that owns both the Python torque on the Pinocchio model and the same law in scalars on the
point-mass model of the controller's walker, :func:`lcw.kernels.laws.closed_loop_rhs`), so
``SimulationOptions(integrator="auto")`` (the default) integrates HZD walks some 30x faster than SciPy's
DOP853 on the Python torque (``integrator="scipy"``), equally accurately (docs/concepts/baselines.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.model.point_mass import point_mass_model
from lcw.model.walker import Walker, load_walker
from lcw.sim.hybrid import StanceAngle


@dataclass(frozen=True)
class HZDGains:
    """Settings of the HZD controller.

    Attributes:
        torso_angle: q3_d, the torso angle held by y1 = 0 (rad from the upward vertical); 2001: pi/6.
        step_angle: theta, the stance-leg angle q1 of the switching surface (rad); 2001: pi/8. On the orbit
            the step starts at -theta.
        alpha: exponent of the Bhat-Bernstein stabilizer, in (0, 1); 2001: 0.9.
        epsilon: time scale of the stabilizer (s), > 0; 2001: 0.1.
        torque_limit: optional saturation of |u_i| (N m); None (default, as in 2001) for none.
        touchdown_tolerance: the swing foot's distance from the ground accepted at the switch (m), > 0: the
            telescopic swing leg takes up this much when it extends at q1 = theta, and its retraction clears
            the ground by this much before (:class:`lcw.sim.StanceAngle`). On the zero dynamics the foot is on
            the ground at the switch; off them, the 2001 output y2 = q1 + q2 leaves no clearance, so with
            0.1 mm a wrong torso mass (+-10 %), a 2 deg slope or 1e-3 rad of noise already end in an early
            touchdown.
    """

    torso_angle: float = math.pi / 6
    step_angle: float = math.pi / 8
    alpha: float = 0.9
    epsilon: float = 0.1
    torque_limit: float | None = None
    touchdown_tolerance: float = 1e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.torso_angle) and abs(self.torso_angle) < math.pi / 2):
            raise ControllerError(f"torso_angle must be in (-pi/2, pi/2) rad, got {self.torso_angle} rad")
        if not (math.isfinite(self.step_angle) and 0.0 < self.step_angle < math.pi / 2):
            raise ControllerError(f"step_angle must be in (0, pi/2) rad, got {self.step_angle} rad")
        if not 0.0 < self.alpha < 1.0:
            raise ControllerError(f"alpha must be in (0, 1), got {self.alpha}")
        if not (math.isfinite(self.epsilon) and self.epsilon > 0.0):
            raise ControllerError(f"epsilon must be > 0 s, got {self.epsilon} s")
        if self.torque_limit is not None and not self.torque_limit > 0.0:
            raise ControllerError(f"torque_limit must be > 0 N m or None, got {self.torque_limit} N m")
        if not (math.isfinite(self.touchdown_tolerance) and 0.0 < self.touchdown_tolerance <= 0.05):
            raise ControllerError(
                f"touchdown_tolerance must be in (0, 0.05] m, got {self.touchdown_tolerance} m"
            )


def bhat_bernstein(y: float, dy: float, alpha: float, epsilon: float) -> float:
    """The finite-time stabilizer v(y, dy) of the double integrator ddy = v (Bhat & Bernstein 1998).

    With psi(x1, x2) = -sgn(x2)|x2|^a - sgn(phi)|phi|^(a/(2-a)), phi = x1 + sgn(x2)|x2|^(2-a)/(2-a),
    returns v = psi(y, eps dy) / eps^2 (units of y per s^2): y reaches 0 in finite time and stays there.
    """
    x2 = epsilon * dy
    phi = y + math.copysign(abs(x2) ** (2.0 - alpha), x2) / (2.0 - alpha)
    psi = -math.copysign(abs(x2) ** alpha, x2) - math.copysign(abs(phi) ** (alpha / (2.0 - alpha)), phi)
    return psi / epsilon**2


class HZDLaw:
    """The 2001 output-zeroing law on the controller's walker (a static state feedback): outputs
    ``y = (q3 - q3_d, q1 + q2)``, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` with v from
    :func:`bhat_bernstein` per output.

    It owns both forms of the law: :meth:`torque` on the walker's Pinocchio model, and :meth:`kernel_args`,
    the same law on the walker's point-mass model for the compiled integrator (None when the walker is not a
    point-mass walker).
    """

    accuracy_factor = 3e-4
    """The compiled integrator holds its local error below 3e-4 (atol + rtol |y|) under this law (0.1 under
    the RHC's tracking). The finite-time stabilizer's fractional powers (``|eps dy|^0.9``, ``|phi|^0.82``,
    only Hoelder continuous at 0) give the closed loop large high derivatives as the outputs converge, and
    5(4) falls behind DOP853 there: over 3 HZD steps at rtol = atol = 1e-10 against a 1e-13 DOP853 solution
    (which a 1e-14 compiled one meets to 5e-12), DOP853 is off by 1e-10 in the post-impact states, 5(4)
    with the factor 0.1 by 1e-8, 1e-3 by 2.7e-10, 3e-4 by 1.0e-10 (1.1e-10 s in the step durations; 2.6e-10
    in the samples, where DOP853's dense output is off by 1.6e-8), at ~2.7x the steps of 0.1
    (docs/concepts/simulator.md)."""

    def __init__(self, walker: Walker, gains: HZDGains) -> None:
        self.walker = walker
        self.gains = gains
        self._S = walker.input_matrix()
        self._args: tuple | None = None
        standard = np.array_equal(self._S, [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]])  # the kernels' S
        self._model = point_mass_model(walker)[0] if standard else None

    # ------------------------------------------------------------------ outputs
    OUTPUT_JACOBIAN = np.array([[0.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    """H = dh/dq of the outputs (constant: they are linear in q)."""

    def outputs(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y = h(q) and dy = H dq (rad, rad/s)."""
        y = np.array([q[2] - self.gains.torso_angle, q[0] + q[1]])
        dy = np.array([dq[2], dq[0] + dq[1]])
        return y, dy

    def decoupling(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(L_g L_f h, L_f^2 h) = (H M^-1 S, -H M^-1 (N + G)) on the controller's model (dH/dt = 0)."""
        return self.walker.output_decoupling(
            self.OUTPUT_JACOBIAN, np.asarray(q, float), np.asarray(dq, float)
        )

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u = (L_g L_f h)^-1 (v - L_f^2 h) with v from :func:`bhat_bernstein` per output (N m)."""
        g = self.gains
        y, dy = self.outputs(q, dq)
        v = np.array([bhat_bernstein(y[i], dy[i], g.alpha, g.epsilon) for i in range(2)])
        LgLf, Lf2 = self.decoupling(q, dq)
        u = np.linalg.solve(LgLf, v - Lf2)
        if g.torque_limit is not None:
            u = np.clip(u, -g.torque_limit, g.torque_limit)
        return u

    def kernel_args(self) -> tuple | None:
        """``(controller model args, (torso_angle, alpha, epsilon, limited, torque_limit (0 if none)))`` for
        :func:`lcw.kernels.laws.closed_loop_rhs`, or None if the walker is not a point-mass walker."""
        if self._model is None:
            return None
        if self._args is None:
            g = self.gains
            limited = g.torque_limit is not None
            self._args = (
                self._model.args,
                (
                    float(g.torso_angle),
                    float(g.alpha),
                    float(g.epsilon),
                    limited,
                    float(g.torque_limit) if g.torque_limit is not None else 0.0,
                ),
            )
        return self._args


class HZDController:
    """The 2001 controller as an :class:`lcw.sim.LawController` (a static state feedback, :class:`HZDLaw`)
    with its switching surface q1 = theta (:attr:`guard`, module doc).

    ``walker`` is the controller's model (it may differ from the simulated plant, e.g. a wrong torso
    mass); it supplies M, N + G and S of eq. (1).
    """

    def __init__(self, walker: Walker, gains: HZDGains | None = None) -> None:
        self._law = HZDLaw(walker, gains or HZDGains())
        g = self._law.gains
        self._guard = StanceAngle(g.step_angle, g.touchdown_tolerance)

    @property
    def walker(self) -> Walker:
        """The controller's model (fixed: a new model is a new controller)."""
        return self._law.walker

    @property
    def gains(self) -> HZDGains:
        """The gains (fixed: new gains are a new controller)."""
        return self._law.gains

    @property
    def guard(self) -> StanceAngle:
        """The switching surface q1 = theta (:class:`lcw.sim.StanceAngle`), read by the simulator."""
        return self._guard

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        pass

    def next_update(self, t: float) -> float | None:
        return None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        pass

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u of :meth:`HZDLaw.torque` (N m)."""
        return self._law.torque(t, q, dq)

    def law(self, t: float) -> HZDLaw:
        """The law (the same at every t)."""
        return self._law


def build_hzd(walker: Walker | None = None, gains: HZDGains | None = None, **changes: float) -> HZDController:
    """The HZD controller on ``walker`` (default: the packaged walker) with ``gains`` (default: 2001's).

    Keyword ``changes`` override fields of the gains, e.g. ``build_hzd(torque_limit=150.0)``.
    """
    base = gains or HZDGains()
    if changes:
        fields = {name: getattr(base, name) for name in HZDGains.__dataclass_fields__}
        unknown = set(changes) - set(fields)
        if unknown:
            raise ControllerError(f"unknown HZD gain(s) {sorted(unknown)}; known: {sorted(fields)}")
        fields.update(changes)
        base = HZDGains(**fields)
    return HZDController(walker or load_walker(), base)


def initial_guess(
    walker: Walker, gains: HZDGains | None = None, pre_impact_rate: float = 1.6
) -> tuple[np.ndarray, np.ndarray]:
    """A post-impact state for the orbit search: the impact map (eqs. 7-10) applied to the pre-impact
    state on the zero dynamics y = dy = 0 at q1 = theta with stance rate ``pre_impact_rate`` (rad/s)."""
    g = gains or HZDGains()
    q = np.array([g.step_angle, -g.step_angle, g.torso_angle])
    dq = np.array([pre_impact_rate, -pre_impact_rate, 0.0])
    imp = walker.impact(q, dq)
    return imp.q_plus, imp.dq_plus
