"""The gait family: one periodic orbit of the RHC's gait parametrization per walking speed, found by
continuation in speed from the default orbit.

**Parametrization.** A gait is (alpha, t_f, dq1f, dq2f) (:class:`lcw.gait.GaitParameters`); its orbit walks
at ``v = d / t_f`` with the step length ``d = 2 r sin(alpha)`` (the feet at the impact configuration
S2^f). At a given speed v the free parameters are x = (alpha, dq1f, dq2f), and ``t_f = 2 r sin(alpha) / v``.

**Admissible orbits.** The periodic orbit of x (:func:`lcw.gait.periodic_orbit`) within the margins of
:class:`FamilySettings` (:func:`lcw.gait.physical_problems`): by default the RHC's planning margins
(:mod:`lcw.rhc.constraints`): peak |u| <= u_max - 10 N m, stance |F_t/F_n| and impulse |F_x/F_y| <=
mu - 0.1, stance F_n >= 10 N, the trailing foot lifting off at >= 0.02 m/s, dq1f + dq2f >= 0.1 rad/s.
alpha stays in ``step_angle_range``, |dq1f|, |dq2f| <= ``max_rate``. And the RHC must be able to correct the
torso: cancelling a torso error within ``correction_error`` (0.03 rad, 0.2 rad/s) in one step may take at
most ``max_correction_torque`` (30 N m) of hip-torque change, on the RHC's prediction linearized on the orbit
(:attr:`FamilyMember.correction_torque`; the default orbit needs 45 N m). Without it the least-CoT orbits
take short fast steps the RHC cannot steer (docs/concepts/gait.md).

**Criterion.** Among the admissible orbits at v, the one of least *cost of transport*: the positive
mechanical work of the two hips over a step per weight and distance, ``CoT = W+ / (M g d)`` with
``W+ = sum_j int max(0, u_j (dq_j - dq3)) dt`` (u_j acts between the torso and leg j: S = [[1, 0],
[0, 1], [-1, -1]]), negative work not recovered. It is evaluated on the prediction under perfect tracking
(601 samples over the step, RK4 steps of at most 5 ms) and minimized by SLSQP (SciPy) over x, from a start
predicted by the previous members. The result is a local optimum, the one the continuation follows.

**Continuation.** From the default orbit (:class:`lcw.gait.GaitParameters`, 0.957 m/s), first to the
criterion's optimum at that speed, then outwards in both directions over the grid of ``speed_step``: each
new member starts from the secant extrapolation of the two previous ones (parameters and fixed point) and
stays within ``trust_region`` of it (one branch of optima, no jumps between branches);
a speed at which the corrector fails is approached in halved steps, down to ``speed_step / 8``; where that
fails too the family ends, and the reason is kept (:attr:`GaitFamily.stopped`). Every member is simulated
over one step by the full simulator (:func:`lcw.gait.verified`).

**Between members** :meth:`GaitFamily.gait` interpolates x and the pre-impact torso state linearly in speed
and solves the orbit at exactly that speed by Newton (the criterion's optimum to second order in the
member spacing), checked against the same margins.

The family is cached on disk (:mod:`lcw.gait.store`); :func:`lcw.gait.gait_family` gives it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from lcw.errors import GaitError
from lcw.gait.design import (
    DESIGN_PREDICTION,
    Gait,
    GaitParameters,
    Margins,
    periodic_orbit,
    physical_problems,
    verified,
)
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.walker import Walker
from lcw.planning.prediction import PredictorSettings, make_predictor
from lcw.planning.reference import ReferenceFamily

PLANNING_MARGINS = Margins(torque=10.0, friction=0.1, normal_force=10.0, lift_off=0.02, approach_rate=0.1)
"""The margins of the family's orbits by default: those the RHC plans with (:mod:`lcw.rhc.constraints`),
and a lift-off speed of 0.02 m/s."""

MEASURE_STEP = 0.005
"""Largest RK4 step of the prediction the cost of transport and the peak torque are measured on (s); it
samples every RK4 step, 601 over a step of up to 3 s."""


@dataclass(frozen=True)
class FamilySettings:
    """What the family covers and how its members are chosen (module doc).

    Attributes:
        speed_range: (lowest, highest) speed to continue to (m/s), 0 < lowest < highest <= 3.
        speed_step: spacing of the members (m/s), in (0, 0.5].
        margins: how far inside the limits every member stays (:class:`lcw.gait.Margins`).
        step_angle_range: (lowest, highest) alpha (rad), within (0, pi/4].
        max_rate: |dq1f|, |dq2f| <= this (rad/s), > 0.
        trust_region: how far each new member's x = (alpha rad, dq1f rad/s, dq2f rad/s) may lie from the
            continuation's prediction, per ``speed_step`` of speed (scaled with the step taken), > 0: the
            family follows one branch of optima (the cost of transport hardly depends on dq2f, and has
            optima on both sides of it).
        correction_error: the torso errors (q3 rad, dq3 rad/s) the RHC must be able to cancel in one
            step, > 0.
        max_correction_torque: the largest hip-torque change that cancelling any torso error within
            ``correction_error`` may take, on the linearization (:func:`correction_torque`; N m), > 0.
        limits: the torque bound and the friction the orbits respect.
        start: the gait the continuation starts from (the default orbit).
    """

    speed_range: tuple[float, float] = (0.4, 1.4)
    speed_step: float = 0.05
    margins: Margins = PLANNING_MARGINS
    step_angle_range: tuple[float, float] = (0.1, math.pi / 4)
    max_rate: float = 5.0
    trust_region: tuple[float, float, float] = (0.03, 0.3, 0.3)
    correction_error: tuple[float, float] = (0.03, 0.2)
    max_correction_torque: float = 30.0
    limits: PhysicalLimits = LIMITS
    start: GaitParameters = field(default_factory=GaitParameters)

    def __post_init__(self) -> None:
        lo, hi = (float(v) for v in self.speed_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and 0.0 < lo < hi <= 3.0):
            raise GaitError(
                f"FamilySettings.speed_range must be 0 < low < high <= 3 m/s, got {self.speed_range!r}"
            )
        if not (math.isfinite(self.speed_step) and 0.0 < self.speed_step <= 0.5):
            raise GaitError(f"FamilySettings.speed_step must be in (0, 0.5] m/s, got {self.speed_step!r}")
        a, b = (float(v) for v in self.step_angle_range)
        if not (0.0 < a < b <= math.pi / 4):
            raise GaitError(
                "FamilySettings.step_angle_range must be 0 < low < high <= pi/4 rad, "
                f"got {self.step_angle_range!r}"
            )
        if len(self.trust_region) != 3 or not all(math.isfinite(v) and v > 0 for v in self.trust_region):
            raise GaitError(
                f"FamilySettings.trust_region must be three numbers > 0 (rad, rad/s, rad/s), got "
                f"{self.trust_region!r}"
            )
        if not (math.isfinite(self.max_rate) and self.max_rate > 0.0):
            raise GaitError(f"FamilySettings.max_rate must be > 0 rad/s, got {self.max_rate!r}")
        e = self.correction_error
        if len(e) != 2 or not all(math.isfinite(v) and v > 0 for v in e):
            raise GaitError(
                f"FamilySettings.correction_error must be two numbers > 0 (rad, rad/s), got {e!r}"
            )
        if not (math.isfinite(self.max_correction_torque) and self.max_correction_torque > 0):
            raise GaitError(
                f"FamilySettings.max_correction_torque must be > 0 N m, got {self.max_correction_torque!r}"
            )
        for name, kind in (("margins", Margins), ("limits", PhysicalLimits), ("start", GaitParameters)):
            if not isinstance(getattr(self, name), kind):
                raise GaitError(
                    f"FamilySettings.{name} must be a {kind.__name__}, got {getattr(self, name)!r}"
                )

    def grid(self) -> np.ndarray:
        """The member speeds: the multiples of ``speed_step`` within ``speed_range`` (m/s)."""
        lo, hi = self.speed_range
        k = np.arange(math.ceil(lo / self.speed_step - 1e-9), math.floor(hi / self.speed_step + 1e-9) + 1)
        return np.round(k * self.speed_step, 12)


@dataclass(frozen=True)
class FamilyMember:
    """One orbit of the family.

    Attributes:
        speed: its walking speed, step length / t_f (m/s).
        gait: the orbit (:class:`lcw.gait.Gait`; ``gait.cycle`` is None when loaded from the cache).
        cost_of_transport: W+ / (M g d) on the orbit (module doc), dimensionless.
        correction_torque: the largest hip-torque change the RHC's plan needs to cancel a torso error within
            ``FamilySettings.correction_error`` in one step, on the linearization (N m).
        peak_torque: largest |u| of the orbit, on the prediction samples of the criterion (N m).
        simulated_peak_torque: largest |u| of the step simulated by the full simulator (N m).
        simulated_cost_of_transport: the cost of transport of that simulated step.
    """

    speed: float
    gait: Gait
    cost_of_transport: float
    correction_torque: float
    peak_torque: float
    simulated_peak_torque: float
    simulated_cost_of_transport: float

    @property
    def unstable_multiplier(self) -> float:
        """The largest |eigenvalue| of the uncontrolled step map of the pre-impact torso state."""
        return float(np.max(np.abs(np.linalg.eigvals(self.gait.monodromy))))

    @property
    def step_length(self) -> float:
        """Step length (m)."""
        return self.speed * self.gait.step_time

    @property
    def x(self) -> np.ndarray:
        """The free parameters (alpha rad, dq1f rad/s, dq2f rad/s)."""
        p = self.gait.params
        return np.array([p.step_angle, *p.final_velocities], dtype=float)

    @property
    def torso_minus(self) -> np.ndarray:
        """The pre-impact torso state (q3-, dq3-) (rad, rad/s)."""
        return np.array([self.gait.q_minus[2], self.gait.dq_minus[2]])


def cost_of_transport(t: np.ndarray, dq: np.ndarray, u: np.ndarray, weight: float, distance: float) -> float:
    """W+ / (weight * distance) from samples (trapezoidal rule): times t (k,) (s), velocities dq (k, 3)
    (rad/s), hip torques u (k, 2) (N m); the hip power of leg j is ``u_j (dq_j - dq3)`` (W)."""
    power = np.asarray(u) * (np.asarray(dq)[:, :2] - np.asarray(dq)[:, 2:3])
    positive = np.maximum(power, 0.0)
    work = float(np.sum(0.5 * (positive[1:] + positive[:-1]) * np.diff(np.asarray(t))[:, None]))
    return work / (weight * distance)


def step_length(walker: Walker, step_angle: float) -> float:
    """The distance between the feet at the impact configuration, 2 r sin(alpha) (m)."""
    return 2.0 * walker.params.r * math.sin(step_angle)


class _Measure:
    """The orbit of x at a speed and its criterion, with the last fixed point as the next Newton start."""

    def __init__(self, walker: Walker, settings: FamilySettings) -> None:
        self.walker, self.settings = walker, settings
        steps = 1 + int(math.ceil(3.0 / MEASURE_STEP))
        self.predictor = make_predictor(walker, PredictorSettings(max_step=MEASURE_STEP, samples=steps))
        self.family = ReferenceFamily()
        self.planning = make_predictor(walker, PredictorSettings())
        self.weight = walker.params.total_mass * walker.params.g

    def params(self, speed: float, x: np.ndarray) -> GaitParameters:
        a, v1, v2 = (float(v) for v in x)
        return GaitParameters(a, step_length(self.walker, a) / speed, (v1, v2), self.settings.limits)

    def orbit(self, speed: float, x: np.ndarray, guess: np.ndarray) -> tuple[Gait, float, float, np.ndarray]:
        """(orbit, cost of transport, peak |u| N m, correction torques N m) of x at ``speed``; raises
        GaitError if there is none."""
        gait = periodic_orbit(self.walker, self.params(speed, x), DESIGN_PREDICTION, guess=guess)
        cot, peak = self.criterion(gait)
        return gait, cot, peak, self.correction(gait)

    def correction(self, gait: Gait) -> np.ndarray:
        """The 16 largest correction torques of the orbit at the RHC's samples and hips, largest first (N m):
        the hip-torque change of the plan that cancels the torso errors of ``correction_error`` (either sign)
        in one step, on the RHC's prediction linearized on the orbit (bumps of both legs, S2^f fixed; the
        least-squares plan of the torque-change term)."""
        p = gait.params
        ref = self.family.build(
            0.0, p.step_time, gait.q_plus[:2], gait.dq_plus[:2], None, p.z2_final, p.dz2_final
        )
        pred = self.planning.predict(ref, gait.torso_post, include_start=True)
        if pred.fell:
            raise GaitError(f"the orbit {p} falls on the RHC's prediction")
        n = self.family.dimension
        J, D = pred.d_torso_plus[:, :n], pred.sample_du[:, :, :n].reshape(-1, n)
        # least-squares torque plan for each unit torso error: min |D p|^2 subject to J p = e
        H = D.T @ D + 1e-12 * np.trace(D.T @ D) * np.eye(n)
        K = np.block([[H, J.T], [J, np.zeros((2, 2))]])
        E = np.diag(np.asarray(self.settings.correction_error, dtype=float))
        plans = np.linalg.solve(K, np.vstack([np.zeros((n, 2)), E]))[:n]
        return np.sort(np.abs(D @ plans).sum(axis=1))[::-1][:16]

    def criterion(self, gait: Gait) -> tuple[float, float]:
        """(cost of transport, peak |u| N m) of the orbit on the prediction, one sample per RK4 step."""
        p = gait.params
        ref = self.family.build(
            0.0, p.step_time, gait.q_plus[:2], gait.dq_plus[:2], None, p.z2_final, p.dz2_final
        )
        pred = self.predictor.predict(ref, gait.torso_post, sensitivity=False)
        if pred.fell:
            raise GaitError(f"the orbit {p} falls on the fine prediction (5 ms RK4 steps)")
        cot = cost_of_transport(
            pred.sample_t, pred.sample_dq, pred.sample_u, self.weight, step_length(self.walker, p.step_angle)
        )
        return cot, float(np.max(np.abs(pred.sample_u)))


def select(
    walker: Walker,
    settings: FamilySettings,
    speed: float,
    x0: np.ndarray,
    guess: np.ndarray,
    measure: _Measure | None = None,
    trust: np.ndarray | None = None,
) -> Gait:
    """The admissible orbit of least cost of transport at ``speed`` (module doc) by SLSQP from
    x0 = (alpha, dq1f, dq2f), with Newton started from the pre-impact torso state ``guess``; with ``trust``,
    within |x - x0| <= trust (rad, rad/s, rad/s).

    Raises:
        GaitError: SLSQP ends without an admissible orbit (with the reason).
    """
    from scipy.optimize import minimize

    m = measure or _Measure(walker, settings)
    mg, lim = settings.margins, settings.limits
    seen: dict[tuple[float, ...], tuple[Gait, float, float, np.ndarray] | None] = {}
    start = {"guess": np.asarray(guess, dtype=float)}
    rows = {"correction": 0}

    def evaluate(x: np.ndarray) -> tuple[Gait, float, float, np.ndarray] | None:
        key = tuple(float(v) for v in x)
        if key not in seen:
            try:
                seen[key] = found = m.orbit(speed, x, start["guess"])
                g = found[0]
                start["guess"] = np.array([g.q_minus[2], g.dq_minus[2]])
            except GaitError:
                seen[key] = None
        return seen[key]

    def objective(x: np.ndarray) -> float:
        r = evaluate(x)
        return 10.0 if r is None else r[1]

    def constraints(x: np.ndarray) -> np.ndarray:
        r = evaluate(x)
        if r is None:
            return -np.ones(6 + rows["correction"])
        g, _, peak, corr = r
        rows["correction"] = corr.size
        return np.concatenate(
            [
                [
                    (lim.u_max - mg.torque - peak) / lim.u_max,
                    lim.mu - mg.friction - g.max_friction_ratio,
                    lim.mu - mg.friction - g.impulse_friction_ratio,
                    (g.min_normal_force - mg.normal_force) / (walker.params.total_mass * walker.params.g),
                    g.trailing_foot_speed - mg.lift_off,
                    x[1] + x[2] - mg.approach_rate,
                ],
                (settings.max_correction_torque - corr.ravel()) / lim.u_max,
            ]
        )

    r = settings.max_rate
    bounds = [settings.step_angle_range, (-r, r), (-r, r)]
    x0 = np.clip(np.asarray(x0, dtype=float), [b[0] for b in bounds], [b[1] for b in bounds])
    if trust is not None:
        bounds = [(max(lo, c - d), min(hi, c + d)) for (lo, hi), c, d in zip(bounds, x0, trust, strict=True)]
    if (first := evaluate(x0)) is not None:
        rows["correction"] = first[3].size
    res = minimize(
        objective,
        x0,
        method="SLSQP",
        bounds=bounds,
        constraints=[{"type": "ineq", "fun": constraints}],
        options={"maxiter": 100, "ftol": 1e-9, "eps": 1e-6},
    )
    best = evaluate(res.x)
    if best is None:  # say what is wrong where it started
        best = evaluate(x0)
        if best is None:
            raise GaitError(
                f"at {speed:.3f} m/s no periodic orbit near the start x = {np.round(x0, 4).tolist()}"
            )
    gait = best[0]
    problems = physical_problems(gait, mg)
    if best[2] > lim.u_max - mg.torque:
        problems.append(f"peak torque {best[2]:.1f} N m > u_max - margin = {lim.u_max - mg.torque:g} N m")
    if float(np.max(best[3])) > settings.max_correction_torque * (1 + 1e-6):
        problems.append(
            f"correcting a torso error of {settings.correction_error} (rad, rad/s) takes "
            f"{float(np.max(best[3])):.1f} N m > {settings.max_correction_torque:g} N m"
        )
    if problems or not res.success:
        raise GaitError(
            f"at {speed:.3f} m/s no admissible orbit found: " + "; ".join(problems or [str(res.message)])
        )
    return gait


def member(walker: Walker, gait: Gait, speed: float, measure: _Measure) -> FamilyMember:
    """The family member of an admissible orbit: its criterion, and one step simulated by the full
    simulator (raises GaitError if that step is not physical)."""
    cot, peak = measure.criterion(gait)
    corr = float(measure.correction(gait)[0])
    gait = verified(walker, gait)
    c = gait.cycle
    assert c is not None
    sim_cot = cost_of_transport(c.t, c.dq, c.u, measure.weight, step_length(walker, gait.params.step_angle))
    return FamilyMember(speed, gait, cot, corr, peak, float(np.max(np.abs(c.u))), sim_cot)


@dataclass(frozen=True)
class GaitFamily:
    """The members, by increasing speed, and why the continuation stopped where it did.

    Attributes:
        members: the :class:`FamilyMember` s, by increasing speed.
        settings: the :class:`FamilySettings` it was built with.
        stopped: (below, above): why there is no member below the slowest / above the fastest
            ("" where the family reaches the end of ``settings.speed_range``).
    """

    members: tuple[FamilyMember, ...]
    settings: FamilySettings
    stopped: tuple[str, str] = ("", "")

    @property
    def speeds(self) -> np.ndarray:
        """The member speeds (m/s)."""
        return np.array([m.speed for m in self.members])

    @property
    def speed_range(self) -> tuple[float, float]:
        """(slowest, fastest) reachable speed (m/s)."""
        return self.members[0].speed, self.members[-1].speed

    def describe_range(self) -> str:
        """The reachable range, and why it ends where it ends."""
        lo, hi = self.speed_range
        why = [
            f"below: {self.stopped[0]}" if self.stopped[0] else "",
            f"above: {self.stopped[1]}" if self.stopped[1] else "",
        ]
        reasons = "; ".join(w for w in why if w)
        return f"{lo:.3f}-{hi:.3f} m/s" + (f" (the continuation stopped {reasons})" if reasons else "")

    def check_speed(self, speed: float) -> float:
        """``speed`` as a float if the family reaches it, else :class:`lcw.errors.GaitError` naming the
        range."""
        lo, hi = self.speed_range
        try:
            v = float(speed)
        except (TypeError, ValueError):
            raise GaitError(f"speed must be a number of m/s, got {speed!r}") from None
        if not (math.isfinite(v) and lo - 1e-9 <= v <= hi + 1e-9):
            raise GaitError(
                f"speed {speed} m/s is outside the gait family: it reaches {self.describe_range()}"
            )
        return min(max(v, lo), hi)

    def gait(self, speed: float, walker: Walker) -> Gait:
        """The orbit at ``speed`` (m/s) on ``walker`` (the family's): a member's, or between two members the
        orbit of the interpolated parameters (module doc).

        Raises:
            GaitError: ``speed`` outside the family (the message names the reachable range), or no
                admissible orbit at the interpolated parameters.
        """
        v = self.check_speed(speed)
        s = self.speeds
        k = int(np.searchsorted(s, v))
        if k < len(s) and abs(s[k] - v) <= 1e-9:
            return self.members[k].gait
        if k > 0 and abs(s[k - 1] - v) <= 1e-9:
            return self.members[k - 1].gait
        a, b = self.members[k - 1], self.members[k]
        w = (v - a.speed) / (b.speed - a.speed)
        x = (1 - w) * a.x + w * b.x
        guess = (1 - w) * a.torso_minus + w * b.torso_minus
        alpha = float(x[0])
        params = GaitParameters(
            alpha, step_length(walker, alpha) / v, (float(x[1]), float(x[2])), self.settings.limits
        )
        gait = periodic_orbit(walker, params, DESIGN_PREDICTION, guess=guess)
        problems = physical_problems(gait, self.settings.margins)
        if problems:
            raise GaitError(
                f"the interpolated orbit at {v:.3f} m/s is not admissible: " + "; ".join(problems)
            )
        return gait

    def member_at(self, speed: float) -> FamilyMember:
        """The member nearest to ``speed`` (m/s) (GaitError outside the family)."""
        v = self.check_speed(speed)
        return self.members[int(np.argmin(np.abs(self.speeds - v)))]

    def table(self) -> str:
        """One line per member: speed, alpha, t_f, step length, dz2f, CoT, peak |u|, unstable multiplier."""
        lines = [
            f"{'v (m/s)':>8} {'alpha':>7} {'t_f (s)':>8} {'d (m)':>6} {'dq1f':>7} {'dq2f':>7} {'S1f q3':>7} "
            f"{'S1f dq3':>8} {'CoT':>7} {'peak u':>7} {'corr u':>7} {'|lam|':>6} {'sim err':>8}"
        ]
        for m in self.members:
            p, g = m.gait.params, m.gait
            lines.append(
                f"{m.speed:8.3f} {p.step_angle:7.4f} {p.step_time:8.4f} {m.step_length:6.3f} "
                f"{p.final_velocities[0]:7.3f} {p.final_velocities[1]:7.3f} {g.torso_post[0]:7.4f} "
                f"{g.torso_post[1]:8.4f} {m.cost_of_transport:7.4f} {m.peak_torque:7.1f} "
                f"{m.correction_torque:7.1f} {m.unstable_multiplier:6.2f} {g.cycle_error:8.1e}"
            )
        return "\n".join(lines)


def build_family(
    walker: Walker,
    settings: FamilySettings | None = None,
    progress: Callable[[FamilyMember], None] | None = None,
) -> GaitFamily:
    """The family by continuation (module doc), without the cache (:func:`lcw.gait.gait_family` caches it).

    Args:
        progress: called with every member as soon as it is found.

    Raises:
        GaitError: not even the start can be continued to a single member of the grid (with the reason).
    """
    s = settings or FamilySettings()
    m = _Measure(walker, s)
    start = periodic_orbit(walker, replace(s.start, limits=s.limits), DESIGN_PREDICTION)
    v0 = step_length(walker, s.start.step_angle) / s.start.step_time
    x_start = np.array([s.start.step_angle, *s.start.final_velocities], dtype=float)
    seed = _Point(v0, x_start, np.array([start.q_minus[2], start.dq_minus[2]]))
    try:
        optimum = _Point.of(v0, select(walker, s, v0, seed.x, seed.guess, m))
    except GaitError as exc:
        raise GaitError(
            f"the gait family cannot be started at the default orbit ({v0:.3f} m/s): {exc}"
        ) from exc
    first = optimum
    grid = s.grid()
    found: list[FamilyMember] = []
    stopped = []
    for targets in (grid[grid < v0][::-1], grid[grid > v0]):
        line, reason = _continue(walker, s, m, first, targets, progress)
        found += line
        stopped.append(reason)
    members = tuple(sorted(found, key=lambda mb: mb.speed))
    if not members:
        raise GaitError(
            f"the gait family cannot be continued from {v0:.3f} m/s: " + "; ".join(r for r in stopped if r)
        )
    return GaitFamily(members, s, (stopped[0], stopped[1]))


@dataclass(frozen=True)
class _Point:
    speed: float
    x: np.ndarray
    guess: np.ndarray

    @staticmethod
    def of(speed: float, gait: Gait) -> _Point:
        p = gait.params
        x = np.array([p.step_angle, *p.final_velocities], dtype=float)
        return _Point(speed, x, np.array([gait.q_minus[2], gait.dq_minus[2]]))


def _continue(
    walker: Walker,
    s: FamilySettings,
    m: _Measure,
    first: _Point,
    targets: np.ndarray,
    progress: Callable[[FamilyMember], None] | None,
) -> tuple[list[FamilyMember], str]:
    """Members at ``targets`` (in the order of continuation) from ``first``; (members, why it stopped)."""
    found: list[FamilyMember] = []
    prev, last = None, first
    for target in targets:
        h = s.speed_step
        while abs(target - last.speed) > 1e-12:
            step = math.copysign(min(h, abs(target - last.speed)), target - last.speed)
            v = float(target) if abs(target - last.speed - step) <= 1e-12 else last.speed + step
            x, guess = last.x, last.guess
            if prev is not None:  # secant predictor
                w = (v - last.speed) / (last.speed - prev.speed)
                x, guess = last.x + w * (last.x - prev.x), last.guess + w * (last.guess - prev.guess)
            try:
                trust = np.asarray(s.trust_region) * abs(step) / s.speed_step
                gait = select(walker, s, v, x, guess, m, trust)
                mb = member(walker, gait, v, m) if v == target else None
            except GaitError as exc:
                h /= 2.0
                if h < s.speed_step / 8.0 - 1e-12:
                    return found, str(exc)
                continue
            prev, last = last, _Point.of(v, gait)
            if mb is not None:
                found.append(mb)
                if progress is not None:
                    progress(mb)
    return found, ""
