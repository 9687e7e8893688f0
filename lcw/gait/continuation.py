"""The gait family by continuation in speed from the default orbit (:func:`build_family`): at each speed the
admissible orbit of least cost of transport (:mod:`lcw.gait.family`: the parametrization, the admissible
orbits and the criterion).

**Criterion.** The cost of transport (:func:`lcw.gait.cost_of_transport`) is evaluated on the prediction
under perfect tracking (601 samples over the step, RK4 steps of at most 5 ms) and minimized by SLSQP (SciPy)
over x (:func:`select`), from a start predicted by the previous members. The result is a local optimum, the
one the continuation follows.

**Continuation.** From the default orbit (:class:`lcw.gait.GaitParameters`, 0.957 m/s), first to the
criterion's optimum at that speed, then outwards in both directions over the grid of ``speed_step``: each
new member starts from the secant extrapolation of the two previous ones (parameters and fixed point) and
stays within ``trust_region`` of it (one branch of optima, no jumps between branches);
a speed at which the corrector fails is approached in halved steps, down to ``speed_step / 8``; where that
fails too the family ends, and the reason is kept (:attr:`lcw.gait.GaitFamily.stopped`). Every member is
simulated over one step by the full simulator (:func:`lcw.gait.verified`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from lcw.errors import GaitError
from lcw.gait.design import (
    DESIGN_PREDICTION,
    Gait,
    GaitParameters,
    periodic_orbit,
    physical_problems,
    verified,
)
from lcw.gait.family import FamilyMember, FamilySettings, GaitFamily, cost_of_transport, step_length
from lcw.model.walker import Walker
from lcw.planning.prediction import PredictorSettings, make_predictor
from lcw.planning.reference import ReferenceFamily

MEASURE_STEP = 0.005
"""Largest RK4 step of the prediction the cost of transport and the peak torque are measured on (s); it
samples every RK4 step, 601 over a step of up to 3 s."""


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
