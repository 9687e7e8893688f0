"""Gait design: the targets S2^f, S1^f of section 5 and the periodic orbit they define.

Gait parameters: the half inter-leg angle at impact alpha (the step angle; default pi/8), the step
duration t_f and the leg velocities at the end of the step (dq1f, dq2f). They fix the leg target of
eq. (12), ``S2^f = (alpha, -alpha, dq1f, dq2f)``: the end lies on the guard q1 + q2 = 0 with the swing
foot ahead (q1 > q2), and the foot comes down iff ``dq1f + dq2f > 0`` (its vertical speed at impact is
``-r sin(alpha) (dq1f + dq2f)``).

With p = 0 the reference of the first decision of a step is the cubic from the post-impact leg state to
S2^f (:mod:`lcw.planning.reference`); the unknown is the torso state just before impact, x- = (q3-, dq3-). One
step of the orbit is: impact map at (S2^f, x-) -> post-impact state -> prediction under perfect tracking
(:mod:`lcw.planning.prediction`) -> torso state at t_f. :func:`design_gait` solves ``P(x-) = x-`` by Newton's
method with backtracking (Jacobian of P by central differences), started from the best point of a coarse scan
of x- (15 x 13 points, coarse RK4). The step-to-step map of the uncontrolled orbit has one strongly unstable
eigenvalue (~7 for the default gait: the torso is an inverted pendulum), which Newton's method does not
mind; the orbit is then verified by one step of the full simulator (:func:`simulate_cycle`).
The targets of eq. (20) are then S1^f = the torso state just after impact, and S2^f.

The orbit is checked and the result says by how much: stance normal force > 0 and |F_t| <= mu F_n through
the step, impulse pushing up with |F_x / F_y| <= mu, trailing foot lifting off, |u| <= u_max. Impossible
parameters raise :class:`lcw.errors.GaitError` with the numbers.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from lcw.errors import GaitError
from lcw.model.impact import ImpactResult
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.walker import Walker
from lcw.planning.prediction import Prediction, PredictorSettings, TorsoPredictor, make_predictor
from lcw.planning.reference import Reference, ReferenceFamily
from lcw.planning.tracking import Tracker
from lcw.sim import FunctionController, SimulationOptions, SimulationResult, Trajectory, simulate

DESIGN_PREDICTION = PredictorSettings(max_step=0.005)
"""The prediction the orbit is found with: half the RHC's RK4 step (0.005 s), so that the designed targets
S1^f are accurate to well below the RHC's tolerance."""


@dataclass(frozen=True)
class GaitParameters:
    """The designer's choice of gait.

    Attributes:
        step_angle: alpha, half the inter-leg angle at impact (rad), in (0, pi/4].
        step_time: t_f, the step duration (s), in (0, 3].
        final_velocities: (dq1f, dq2f), stance and swing leg angular velocities just before impact
            (rad/s); dq1f + dq2f > 0 (swing foot moving down at impact).
        limits: the torque bound and the ground friction the orbit must respect.
    """

    step_angle: float = math.pi / 8
    step_time: float = 0.8
    final_velocities: tuple[float, float] = (1.4, -0.98)
    limits: PhysicalLimits = LIMITS

    def __post_init__(self) -> None:
        a, tf = self.step_angle, self.step_time
        if not (math.isfinite(a) and 0.0 < a <= math.pi / 4):
            raise GaitError(f"step angle must be in (0, pi/4] rad, got {a} rad")
        if not (math.isfinite(tf) and 0.0 < tf <= 3.0):
            raise GaitError(f"step time must be in (0, 3] s, got {tf} s")
        v1, v2 = (float(v) for v in self.final_velocities)
        if not (math.isfinite(v1) and math.isfinite(v2)):
            raise GaitError(f"final leg velocities must be finite, got ({v1}, {v2}) rad/s")
        if not v1 + v2 > 0.0:
            raise GaitError(
                f"the swing foot must move down at impact: dq1f + dq2f = {v1 + v2:.4g} rad/s must be > 0 "
                f"(got dq1f = {v1} rad/s, dq2f = {v2} rad/s)"
            )
        if not isinstance(self.limits, PhysicalLimits):
            raise GaitError(f"limits must be a lcw.model.PhysicalLimits, got {self.limits!r}")

    @property
    def z2_final(self) -> np.ndarray:
        """z2^f = (alpha, -alpha) (rad)."""
        return np.array([self.step_angle, -self.step_angle])

    @property
    def dz2_final(self) -> np.ndarray:
        """dz2^f = (dq1f, dq2f) (rad/s)."""
        return np.array([float(v) for v in self.final_velocities])


@dataclass(frozen=True)
class Gait:
    """A designed periodic orbit and its targets.

    Attributes:
        params: the gait parameters.
        q_minus, dq_minus: state just before impact on the orbit (rad, rad/s).
        q_plus, dq_plus: state just after impact (relabeled), the start of every step.
        torso_post: S1^f = (q3+, dq3+) (rad, rad/s), the target of eq. (20).
        z2_final, dz2_final: S2^f (rad, rad/s).
        monodromy: (2, 2) Jacobian of the uncontrolled step-to-step map of the pre-impact torso state.
        peak_torque: largest |u| on the orbit's prediction samples (N m).
        min_normal_force: smallest stance F_n (N); max_friction_ratio: largest |F_t/F_n|.
        impulse: ground impulse at impact (N s); impulse_friction_ratio: |F_x/F_y| of it.
        trailing_foot_speed: vertical speed of the trailing foot after impact (m/s, > 0 lifts off).
        fixed_point_residual: |P(x-) - x-| at the solution (rad, rad/s).
        newton_iterations: Newton iterations used.
        cycle: one period of the orbit simulated by :func:`lcw.sim.simulate` (full model, legs tracking
            the p = 0 reference), or None if not verified.
        cycle_error: largest |post-impact state - designed post-impact state| of that simulated step
            (rad, rad/s); it checks the prediction (RK4 on the unactuated row) against the simulator.
    """

    params: GaitParameters
    q_minus: np.ndarray
    dq_minus: np.ndarray
    q_plus: np.ndarray
    dq_plus: np.ndarray
    torso_post: np.ndarray
    z2_final: np.ndarray
    dz2_final: np.ndarray
    monodromy: np.ndarray
    peak_torque: float
    min_normal_force: float
    max_friction_ratio: float
    impulse: np.ndarray
    impulse_friction_ratio: float
    trailing_foot_speed: float
    fixed_point_residual: float
    newton_iterations: int
    cycle: Trajectory | None = None
    cycle_error: float = math.nan

    @property
    def step_time(self) -> float:
        """t_f (s)."""
        return self.params.step_time

    @property
    def step_length(self) -> float:
        """Distance between the feet at impact, 2 r sin(alpha) for unit legs (m); here from the model."""
        return float(2.0 * math.sin(self.params.step_angle))

    @property
    def speed(self) -> float:
        """Average walking speed on the orbit (m/s)."""
        return self.step_length / self.params.step_time

    def summary(self) -> str:
        """A few lines describing the orbit, with units."""
        p = self.params
        ev = np.linalg.eigvals(self.monodromy)
        return "\n".join(
            [
                f"gait: alpha = {p.step_angle:.4f} rad, t_f = {p.step_time:.3f} s, "
                f"dz2f = ({p.final_velocities[0]:.3f}, {p.final_velocities[1]:.3f}) rad/s",
                f"  post-impact torso S1^f = ({self.torso_post[0]:.5f} rad, {self.torso_post[1]:.5f} rad/s), "
                f"pre-impact torso = ({self.q_minus[2]:.5f} rad, {self.dq_minus[2]:.5f} rad/s)",
                f"  peak |u| = {self.peak_torque:.1f} N m, min F_n = {self.min_normal_force:.1f} N, "
                f"max |F_t/F_n| = {self.max_friction_ratio:.3f}, "
                f"impulse ratio = {self.impulse_friction_ratio:.3f}, "
                f"trailing foot vy+ = {self.trailing_foot_speed:.3f} m/s",
                f"  uncontrolled step-map eigenvalues {np.round(ev, 3).tolist()}, "
                f"fixed-point residual {self.fixed_point_residual:.1e}, "
                f"simulated-cycle error {self.cycle_error:.1e}",
            ]
        )


def _orbit_step(
    impact: Callable[[np.ndarray, np.ndarray], ImpactResult],
    predictor: TorsoPredictor,
    family: ReferenceFamily,
    params: GaitParameters,
    x_minus: np.ndarray,
    jacobian: bool,
) -> tuple[np.ndarray, np.ndarray | None, Prediction]:
    """One uncontrolled step (p = 0) from the pre-impact torso state x-: returns P(x-), dP/dx-, prediction.

    ``impact`` is the impact map of eqs. (7)-(10) the step starts with (the walker's, or a predictor's on
    another model). The Jacobian is by central differences of P (step 1e-6).
    """
    zf, vf = params.z2_final, params.dz2_final

    def step_map(x: np.ndarray) -> Prediction:
        imp = impact(np.array([zf[0], zf[1], x[0]]), np.array([vf[0], vf[1], x[1]]))
        q0, dq0 = imp.q_plus, imp.dq_plus
        ref = family.build(0.0, params.step_time, q0[:2], dq0[:2], None, zf, vf)
        return predictor.predict(ref, np.array([q0[2], dq0[2]]), sensitivity=False)

    pred = step_map(x_minus)
    if pred.fell or not jacobian:
        return pred.torso_minus, None, pred
    e = 1e-6
    J = np.zeros((2, 2))
    for j in range(2):
        dx = np.zeros(2)
        dx[j] = e
        pp, pm = step_map(x_minus + dx), step_map(x_minus - dx)
        if pp.fell or pm.fell:
            return pred.torso_minus, None, pred
        J[:, j] = (pp.torso_minus - pm.torso_minus) / (2.0 * e)
    return pred.torso_minus, J, pred


def _fixed_point(
    step: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray | None, Prediction]],
    x: np.ndarray,
    tol: float,
    max_iterations: int,
    params: GaitParameters,
) -> tuple[np.ndarray, float, np.ndarray, Prediction, int]:
    """Newton with backtracking on ``P(x-) = x-`` from x: (x-, residual, dP/dx-, prediction, iterations).
    Raises :class:`lcw.errors.GaitError` if it stalls, the torso falls or the Jacobian is singular."""
    px, J, pred = step(x)
    F = px - x
    if J is None:
        raise GaitError(f"the torso falls near the starting point x- = {x.tolist()}")
    it = 0
    while it < max_iterations and np.linalg.norm(F) > tol:
        it += 1
        try:
            dx = np.linalg.solve(J - np.eye(2), -F)
        except np.linalg.LinAlgError as exc:
            raise GaitError(f"fixed-point Newton: singular Jacobian at x- = {x.tolist()}") from exc
        lam = 1.0
        while True:
            xn = x + lam * dx
            pxn, Jn, predn = step(xn)
            Fn = pxn - xn
            if (
                not predn.fell
                and Jn is not None
                and np.linalg.norm(Fn) < (1.0 - 1e-4 * lam) * np.linalg.norm(F)
            ):
                break
            lam *= 0.5
            if lam < 1e-4:
                raise GaitError(
                    f"no periodic orbit found for alpha = {params.step_angle:.4f} rad, "
                    f"t_f = {params.step_time} s, dz2f = {tuple(params.final_velocities)} rad/s: "
                    f"Newton stalled at pre-impact torso ({x[0]:.4f} rad, {x[1]:.4f} rad/s) "
                    f"with residual {np.linalg.norm(F):.2e}"
                )
        x, F, J, pred = xn, Fn, Jn, predn
    return x, float(np.linalg.norm(F)), J, pred, it


def torso_orbit(
    predictor: TorsoPredictor,
    params: GaitParameters,
    x_minus: np.ndarray,
    tol: float = 1e-9,
    max_iterations: int = 8,
) -> tuple[np.ndarray, np.ndarray, float]:
    """The periodic orbit of the gait ``params`` on the model of ``predictor`` (p = 0, the predictor's own
    impact map), by Newton from the pre-impact torso state ``x_minus``: ``(x-, x+, residual)`` with x+ the
    torso state just after the impact (the target S1^f of that model). Unlike :func:`design_gait` there is
    no scan, no physical check and no simulation: it follows an orbit known nearby, e.g. the designed gait's
    on a model whose torso mass or slope an estimator has changed. Raises :class:`lcw.errors.GaitError`."""
    family = ReferenceFamily()
    x, residual, _J, _pred, _it = _fixed_point(
        lambda x: _orbit_step(predictor.impact, predictor, family, params, x, jacobian=True),
        np.asarray(x_minus, dtype=float),
        tol,
        max_iterations,
        params,
    )
    if residual > 1e3 * tol:
        raise GaitError(f"no periodic orbit of the gait on this model: residual {residual:.2e}")
    zf, vf = params.z2_final, params.dz2_final
    imp = predictor.impact(np.array([zf[0], zf[1], x[0]]), np.array([vf[0], vf[1], x[1]]))
    return x, np.array([imp.q_plus[2], imp.dq_plus[2]]), residual


def periodic_orbit(
    walker: Walker,
    params: GaitParameters | None = None,
    predictor_settings: PredictorSettings | None = None,
    tol: float = 1e-11,
    max_iterations: int = 40,
    guess: np.ndarray | None = None,
) -> Gait:
    """The fixed point of the uncontrolled step map (module doc) and its physical measures, neither checked
    against the limits nor simulated (:func:`design_gait` does both).

    Args:
        guess: a pre-impact torso state (q3-, dq3-) (rad, rad/s) to start Newton from (e.g. a neighbouring
            orbit's); None: the best point of the coarse scan.

    Raises:
        GaitError: no fixed point found, or the torso falls on every candidate (numbers in the message).
    """
    params = params or GaitParameters()
    family = ReferenceFamily()  # p = 0 on the orbit: only the base (cubic) matters
    predictor = make_predictor(walker, predictor_settings or DESIGN_PREDICTION)
    if guess is None:
        x = _scan(walker, family, params)
    else:
        x = np.asarray(guess, dtype=float)
        if x.shape != (2,) or not np.all(np.isfinite(x)):
            raise GaitError(
                f"the guess must be a finite pre-impact torso state (q3 rad, dq3 rad/s), got {guess!r}"
            )
    # Newton with backtracking on the residual norm.
    x, residual, J, pred, it = _fixed_point(
        lambda x: _orbit_step(walker.impact, predictor, family, params, x, jacobian=True),
        x,
        tol,
        max_iterations,
        params,
    )
    if residual > 1e3 * tol:
        raise GaitError(
            f"no periodic orbit found for alpha = {params.step_angle:.4f} rad, t_f = {params.step_time} s, "
            f"dz2f = {tuple(params.final_velocities)} rad/s: "
            f"residual {residual:.2e} after {it} Newton iterations"
        )
    if abs(x[0]) > math.pi / 2 - 0.05:
        raise GaitError(f"the orbit's torso angle {x[0]:.3f} rad is too close to horizontal")
    # The orbit: pre-impact state (x = P(x)), impact, and the step's prediction for the checks.
    q_minus = np.array([params.step_angle, -params.step_angle, x[0]])
    dq_minus = np.array([params.final_velocities[0], params.final_velocities[1], x[1]])
    final_imp = walker.impact(q_minus, dq_minus)
    u_peak = float(np.max(np.abs(pred.sample_u)))
    fn = pred.sample_force[:, 1]
    ratio = np.abs(pred.sample_force[:, 0]) / np.where(fn > 0, fn, np.nan)
    return Gait(
        params=params,
        q_minus=q_minus,
        dq_minus=dq_minus,
        q_plus=final_imp.q_plus,
        dq_plus=final_imp.dq_plus,
        torso_post=np.array([final_imp.q_plus[2], final_imp.dq_plus[2]]),
        z2_final=params.z2_final,
        dz2_final=params.dz2_final,
        monodromy=J,
        peak_torque=u_peak,
        min_normal_force=float(np.min(fn)),
        max_friction_ratio=float(np.nanmax(ratio)) if np.all(fn > 0) else float("inf"),
        impulse=final_imp.impulse,
        impulse_friction_ratio=final_imp.friction_ratio,
        trailing_foot_speed=float(final_imp.trailing_foot_velocity[1]),
        fixed_point_residual=residual,
        newton_iterations=it,
    )


def _scan(walker: Walker, family: ReferenceFamily, params: GaitParameters) -> np.ndarray:
    """The best point of a coarse scan of the pre-impact torso state (15 x 13 points, coarse RK4)."""
    coarse = make_predictor(walker, PredictorSettings(max_step=0.02, samples=4))
    best: tuple[float, np.ndarray] | None = None
    for q3 in np.linspace(-0.2, 1.2, 15):
        for dq3 in np.linspace(-3.0, 3.0, 13):
            x = np.array([q3, dq3])
            px, _, pred = _orbit_step(walker.impact, coarse, family, params, x, jacobian=False)
            if pred.fell:
                continue
            res = float(np.linalg.norm(px - x))
            if best is None or res < best[0]:
                best = (res, x)
    if best is None:
        raise GaitError(
            f"no periodic orbit: with alpha = {params.step_angle:.4f} rad, t_f = {params.step_time} s, "
            f"dz2f = {tuple(params.final_velocities)} rad/s "
            "the torso falls from every scanned pre-impact state"
        )
    return best[1]


def design_gait(
    walker: Walker,
    params: GaitParameters | None = None,
    predictor_settings: PredictorSettings | None = None,
    tol: float = 1e-11,
    max_iterations: int = 40,
    verify: bool = True,
    guess: np.ndarray | None = None,
) -> Gait:
    """Solve the fixed point of the uncontrolled step map (:func:`periodic_orbit`) and check the orbit against
    the limits (see the module doc).

    With ``verify`` one step of the orbit is also simulated with :func:`lcw.sim.simulate` (full model,
    contact checks on) and stored as :attr:`Gait.cycle`, with its post-impact error :attr:`Gait.cycle_error`.

    Raises:
        GaitError: no fixed point found, the torso falls on every candidate, or the orbit violates a
            physical check (numbers in the message).
    """
    gait = periodic_orbit(walker, params, predictor_settings, tol, max_iterations, guess)
    problems = physical_problems(gait)
    if problems:
        raise GaitError(f"the periodic orbit {_where(gait.params)} is not physical: " + "; ".join(problems))
    return verified(walker, gait) if verify else gait


def verified(walker: Walker, gait: Gait) -> Gait:
    """The gait with one step of its orbit simulated by :func:`lcw.sim.simulate` (full model, contact checks
    on) as :attr:`Gait.cycle` and the post-impact error of that step as :attr:`Gait.cycle_error`.

    Raises:
        GaitError: the simulated step is not physical.
    """
    result = simulate_cycle(walker, gait)
    if not result.ok:
        raise GaitError(f"the designed orbit fails in simulation: {result.message}")
    step = result.steps[0]
    err = float(np.max(np.abs(np.concatenate([step.q_post - gait.q_plus, step.dq_post - gait.dq_plus]))))
    return replace(gait, cycle=result.trajectory, cycle_error=err)


def base_reference_controller(walker: Walker, gait: Gait) -> FunctionController:
    """The legs track the p = 0 reference of every step (cubic from the post-impact state to S2^f over
    t_f), by input-output linearization: the uncontrolled orbit of the gait, no decisions."""
    tracker = Tracker(walker)
    family = ReferenceFamily()
    state: dict[str, Reference] = {}

    class _Base(FunctionController):
        def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
            super().start_step(t, q, dq)
            state["ref"] = family.build(t, gait.step_time, q[:2], dq[:2], None, gait.z2_final, gait.dz2_final)

    def law(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        ref = state["ref"]
        z, v, a = ref.evaluate(ref.t0 + t)
        return tracker.torque(q, dq, z, v, a)

    return _Base(law)


def simulate_cycle(walker: Walker, gait: Gait, steps: int = 1) -> SimulationResult:
    """Simulate ``steps`` steps of the designed orbit from its post-impact state under
    :func:`base_reference_controller` (returns the :class:`lcw.sim.SimulationResult`)."""
    options = SimulationOptions(mu=gait.params.limits.mu)
    return simulate(
        walker, base_reference_controller(walker, gait), gait.q_plus, gait.dq_plus, steps, options
    )


@dataclass(frozen=True)
class Margins:
    """How far inside the physical limits an orbit must stay (all 0: the limits themselves).

    Attributes:
        torque: peak |u| <= u_max - torque (N m), >= 0.
        friction: stance |F_t/F_n| and impulse |F_x/F_y| <= mu - friction, >= 0.
        normal_force: stance F_n >= normal_force (N), and F_n > 0 in any case; >= 0.
        lift_off: trailing-foot vertical speed after impact >= lift_off (m/s), and > 0 in any case; >= 0.
        approach_rate: dq1f + dq2f >= approach_rate (rad/s), and > 0 in any case; >= 0.
    """

    torque: float = 0.0
    friction: float = 0.0
    normal_force: float = 0.0
    lift_off: float = 0.0
    approach_rate: float = 0.0

    def __post_init__(self) -> None:
        units = {
            "torque": "N m",
            "friction": "",
            "normal_force": "N",
            "lift_off": "m/s",
            "approach_rate": "rad/s",
        }
        for name, unit in units.items():
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise GaitError(f"Margins.{name} must be a finite number >= 0 {unit}, got {v!r}")


def physical_problems(g: Gait, margins: Margins | None = None) -> list[str]:
    """What makes the orbit not physical, or not within ``margins`` of the limits (empty: none), with the
    numbers: stance F_n, stance and impulse friction, the impulse pushing up, trailing-foot lift-off, the
    swing foot coming down, the peak torque."""
    m = margins or Margins()
    p = g.params
    problems = []
    if g.min_normal_force <= 0.0 or g.min_normal_force < m.normal_force:
        problems.append(
            f"stance normal force drops to {g.min_normal_force:.1f} N (needs > 0 and >= {m.normal_force} N)"
        )
    mu, u_max = p.limits.mu, p.limits.u_max
    if g.max_friction_ratio > mu - m.friction:
        problems.append(
            f"stance friction ratio {g.max_friction_ratio:.3f} > mu - margin = {mu - m.friction:g}"
        )
    if g.impulse[1] <= 0.0:
        problems.append(f"impact impulse F_y = {g.impulse[1]:.3f} N s does not push up")
    elif g.impulse_friction_ratio > mu - m.friction:
        problems.append(
            f"impulse friction ratio {g.impulse_friction_ratio:.3f} > mu - margin = {mu - m.friction:g}"
        )
    if g.trailing_foot_speed <= 0.0 or g.trailing_foot_speed < m.lift_off:
        problems.append(
            f"trailing foot does not lift off (vertical speed {g.trailing_foot_speed:.4f} m/s, needs > 0 and "
            f">= {m.lift_off} m/s)"
        )
    rate = float(np.sum(p.dz2_final))
    if rate < m.approach_rate:
        problems.append(f"swing foot approach dq1f + dq2f = {rate:.3f} rad/s < {m.approach_rate} rad/s")
    if g.peak_torque > u_max - m.torque:
        problems.append(f"peak torque {g.peak_torque:.1f} N m > u_max - margin = {u_max - m.torque:g} N m")
    return problems


def _where(p: GaitParameters) -> str:
    return (
        f"(alpha = {p.step_angle:.4f} rad, t_f = {p.step_time} s, dz2f = {tuple(p.final_velocities)} rad/s)"
    )
