"""The HZD baseline: the finite-time output-zeroing controller of Grizzle, Abba & Plestan (2001).

The peer a user would pick instead of the RHC, on the same Pinocchio model (coordinates of
:mod:`lcw.model`). Two outputs, as many as inputs (Grizzle et al. 2001, section V)::

    y1 = q3 - q3_d                      (torso held at q3_d = pi/6, leaning forward)
    y2 = q1 + q2 - o(q1)                (swing leg the mirror image of the stance leg)

are driven to zero by input-output linearization, ``u = (L_g L_f h)^-1 (v - L_f^2 h)`` with
``L_g L_f h = H M^-1 S`` and ``L_f^2 h = dH/dt dq - H M^-1 (N + G)`` from eq. (1) (H = dh/dq), and the
Bhat-Bernstein finite-time stabilizer per output, with ``alpha = 0.9`` and ``epsilon = 0.1`` s::

    phi = y + sgn(eps dy) |eps dy|^(2 - alpha) / (2 - alpha)
    v   = (-sgn(eps dy) |eps dy|^alpha - sgn(phi) |phi|^(alpha / (2 - alpha))) / eps^2

**The guard and the offset o(q1).** In 2001 the impact is declared when q1 reaches the step angle
theta = pi/8 (the telescopic swing leg touches down there), where y2 = q1 + q2 = 0 holds anyway once
the output has converged. Our simulator (:mod:`lcw.hybrid`) detects the impact physically, as the
upward zero crossing of the swing-foot height, i.e. of ``q1 + q2`` with ``q1 > q2``. With the 2001
output y2 = q1 + q2 held at zero in finite time, ``q1 + q2`` stays at zero and never crosses it: the
swing foot grazes the ground with zero vertical speed (``dq1 + dq2 = 0``) and the impact is never
detected. We keep the simulator unchanged and add a small offset that vanishes at both ends of the step::

    o(q1) = -2 theta k s^4 (1 - s),     s = (q1 + theta) / (2 theta)

so that on y2 = 0 the swing foot is lifted slightly (``q1 + q2 = o <= 0``) late in the step and the
impact happens exactly at q1 = theta with ``d(q1 + q2)/dq1 = k`` (the foot moves down at
``r sin(theta) k dq1`` m/s). o and o' vanish at s = 0 (the post-impact configuration q1 = -theta is
on y2 = 0) and ``|o| <= 0.082 * 2 theta k`` (0.0064 rad for k = 0.1). k -> 0 is the 2001 controller;
:func:`find_hzd_orbit` at several k shows how the orbit converges to that limit (notes/proof_and_speed.md).

**Simulation.** The controller hands its law to the simulator's compiled integrator
(:meth:`HZDController.compiled_law`, :class:`lcw.fast_hybrid.HZDLaw`: the same law in scalars on the point-mass
model of the controller's walker), so ``SimulationOptions(integrator="auto")`` (the default) integrates HZD
walks some 30x faster than SciPy's DOP853 on :meth:`HZDController.torque` (``integrator="scipy"``), equally
accurately (notes/hzd_compiled.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.compiled import compiled_model
from lcw.errors import ControllerError
from lcw.fast_hybrid import HZDLaw
from lcw.hybrid import SimulationOptions
from lcw.model import Walker, load_walker
from lcw.poincare import PeriodicOrbit, StepMap, find_fixed_point, to_section

OFFSET_POWER = 4
"""n in o(q1) = -2 theta k s^n (1 - s): o, o' vanish at s = 0 and o is small until late in the step."""


@dataclass(frozen=True)
class HZDGains:
    """Settings of the HZD controller.

    Attributes:
        torso_angle: q3_d, the torso angle held by y1 = 0 (rad from the upward vertical); 2001: pi/6.
        step_angle: theta, the stance-leg angle q1 at impact (rad); 2001: pi/8. The step starts at -theta.
        alpha: exponent of the Bhat-Bernstein stabilizer, in (0, 1); 2001: 0.9.
        epsilon: time scale of the stabilizer (s), > 0; 2001: 0.1.
        approach: k = d(q1 + q2)/dq1 at impact on y2 = 0 (dimensionless, >= 0): how fast the swing
            foot comes down; k -> 0 is the 2001 output (see the module doc).
        torque_limit: optional saturation of |u_i| (N m); None (default, as in 2001) for none.
    """

    torso_angle: float = math.pi / 6
    step_angle: float = math.pi / 8
    alpha: float = 0.9
    epsilon: float = 0.1
    approach: float = 0.1
    torque_limit: float | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.torso_angle) and abs(self.torso_angle) < math.pi / 2):
            raise ControllerError(f"torso_angle must be in (-pi/2, pi/2) rad, got {self.torso_angle} rad")
        if not (math.isfinite(self.step_angle) and 0.0 < self.step_angle < math.pi / 2):
            raise ControllerError(f"step_angle must be in (0, pi/2) rad, got {self.step_angle} rad")
        if not 0.0 < self.alpha < 1.0:
            raise ControllerError(f"alpha must be in (0, 1), got {self.alpha}")
        if not (math.isfinite(self.epsilon) and self.epsilon > 0.0):
            raise ControllerError(f"epsilon must be > 0 s, got {self.epsilon} s")
        if not (math.isfinite(self.approach) and 0.0 <= self.approach < 1.0):
            raise ControllerError(f"approach k must be in [0, 1), got {self.approach}")
        if self.torque_limit is not None and not self.torque_limit > 0.0:
            raise ControllerError(f"torque_limit must be > 0 N m or None, got {self.torque_limit} N m")


def bhat_bernstein(y: float, dy: float, alpha: float, epsilon: float) -> float:
    """The finite-time stabilizer v(y, dy) of the double integrator ddy = v (Bhat & Bernstein 1998).

    With psi(x1, x2) = -sgn(x2)|x2|^a - sgn(phi)|phi|^(a/(2-a)), phi = x1 + sgn(x2)|x2|^(2-a)/(2-a),
    returns v = psi(y, eps dy) / eps^2 (units of y per s^2): y reaches 0 in finite time and stays there.
    """
    x2 = epsilon * dy
    phi = y + math.copysign(abs(x2) ** (2.0 - alpha), x2) / (2.0 - alpha)
    psi = -math.copysign(abs(x2) ** alpha, x2) - math.copysign(abs(phi) ** (alpha / (2.0 - alpha)), phi)
    return psi / epsilon**2


class HZDController:
    """The 2001 controller as an :class:`lcw.hybrid.Controller` (a static state feedback).

    ``walker`` is the controller's model (it may differ from the simulated plant, e.g. a wrong torso
    mass); it supplies M, N + G and S of eq. (1).
    """

    def __init__(self, walker: Walker, gains: HZDGains | None = None) -> None:
        self.walker = walker
        self.gains = gains or HZDGains()
        self._S = walker.input_matrix()

    # ------------------------------------------------------------------ outputs
    def offset(self, q1: float) -> tuple[float, float, float]:
        """o(q1), o'(q1), o''(q1) of the swing-leg output (rad, 1, 1/rad)."""
        th, k, n = self.gains.step_angle, self.gains.approach, OFFSET_POWER
        w = 2.0 * th
        s = (q1 + th) / w
        o = -w * k * s**n * (1.0 - s)
        do = -k * (n * s ** (n - 1) * (1.0 - s) - s**n)
        ddo = -(k / w) * (n * (n - 1) * s ** (n - 2) * (1.0 - s) - 2.0 * n * s ** (n - 1))
        return o, do, ddo

    def outputs(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """y = h(q) and dy = H dq (rad, rad/s)."""
        o, do, _ = self.offset(float(q[0]))
        y = np.array([q[2] - self.gains.torso_angle, q[0] + q[1] - o])
        dy = np.array([dq[2], (1.0 - do) * dq[0] + dq[1]])
        return y, dy

    def output_jacobian(self, q: np.ndarray) -> np.ndarray:
        """H = dh/dq, 2x3."""
        _, do, _ = self.offset(float(q[0]))
        return np.array([[0.0, 0.0, 1.0], [1.0 - do, 1.0, 0.0]])

    # ------------------------------------------------------------------ protocol
    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        pass

    def next_update(self, t: float) -> float | None:  # noqa: D102
        return None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        pass

    def decoupling(self, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(L_g L_f h, L_f^2 h) = (H M^-1 S, dH/dt dq - H M^-1 (N + G)) on the controller's model."""
        q = np.asarray(q, dtype=float)
        dq = np.asarray(dq, dtype=float)
        M = self.walker.mass_matrix(q)
        b = self.walker.bias(q, dq)
        H = self.output_jacobian(q)
        _, _, ddo = self.offset(float(q[0]))
        Minv_S_b = np.linalg.solve(M, np.column_stack([self._S, b]))
        LgLf = H @ Minv_S_b[:, :2]
        Lf2 = np.array([0.0, -ddo * dq[0] ** 2]) - H @ Minv_S_b[:, 2]
        return LgLf, Lf2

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

    def compiled_law(self, t: float) -> HZDLaw | None:
        """This controller's law for the simulator's compiled integrator (:class:`lcw.hybrid.CompiledLawController`,
        :class:`lcw.fast_hybrid.HZDLaw`): the same outputs, offset, decoupling and stabilizer on the point-mass
        model of :attr:`walker`; the same at every t (a static feedback). None if :attr:`walker` is not a
        point-mass walker (:func:`lcw.compiled.compiled_model`) or a subclass overrides a part of the law
        (the simulator then integrates :meth:`torque` by SciPy)."""
        hit = self.__dict__.get("_compiled_law")
        if hit is None or hit[0] is not self.gains or hit[1] is not self.walker:
            hit = (self.gains, self.walker, self._build_compiled_law())
            self._compiled_law = hit
        return hit[2]

    def _build_compiled_law(self) -> HZDLaw | None:
        cls = type(self)
        parts = ("torque", "decoupling", "outputs", "output_jacobian", "offset")
        if any(getattr(cls, name) is not getattr(HZDController, name) for name in parts):
            return None
        if not np.array_equal(self._S, [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0]]):
            return None
        model = compiled_model(self.walker)[0]
        if model is None:
            return None
        g = self.gains
        return HZDLaw(
            model, g.torso_angle, g.step_angle, g.approach, g.alpha, g.epsilon, g.torque_limit, OFFSET_POWER
        )


def build_hzd(walker: Walker | None = None, gains: HZDGains | None = None, **changes: float) -> HZDController:
    """The HZD controller on ``walker`` (default: the packaged walker) with ``gains`` (default: 2001's).

    Keyword ``changes`` override fields of the gains, e.g. ``build_hzd(approach=0.05)``. For
    ``scripts/walk.py --controller hzd``: start the run at :func:`find_hzd_orbit`'s ``q_post, dq_post``.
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
    dq = np.array([pre_impact_rate, -(1.0 - g.approach) * pre_impact_rate, 0.0])
    imp = walker.impact(q, dq)
    return imp.q_plus, imp.dq_plus


def find_hzd_orbit(
    walker: Walker | None = None,
    gains: HZDGains | None = None,
    options: SimulationOptions | None = None,
    *,
    plant: Walker | None = None,
    tol: float = 1e-9,
    fd_step: float = 1e-5,
) -> PeriodicOrbit:
    """The periodic orbit of the HZD controller (model ``walker``) on ``plant`` (default: the same walker),
    with its Poincaré multipliers (see :func:`lcw.poincare.find_fixed_point`)."""
    walker = walker or load_walker()
    gains = gains or HZDGains()
    plant = plant or walker
    controller = HZDController(walker, gains)
    step_map = StepMap(plant, lambda: controller, options)
    q0, dq0 = initial_guess(walker, gains)
    return find_fixed_point(step_map, to_section(q0, dq0), iterations=3, tol=tol, fd_step=fd_step)
