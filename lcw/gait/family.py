"""The gait family: one periodic orbit of the RHC's gait parametrization per walking speed, found by
continuation in speed from the default orbit (:mod:`lcw.gait.continuation`); here what it covers
(:class:`FamilySettings`), its members (:class:`FamilyMember`) and the family itself (:class:`GaitFamily`).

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
[0, 1], [-1, -1]]), negative work not recovered (:func:`cost_of_transport`; how it is evaluated and
minimized: :mod:`lcw.gait.continuation`).

**Between members** :meth:`GaitFamily.gait` interpolates x and the pre-impact torso state linearly in speed
and solves the orbit at exactly that speed by Newton (the criterion's optimum to second order in the
member spacing), checked against the same margins.

The family is cached on disk (:mod:`lcw.gait.store`); :func:`lcw.gait.gait_family` gives it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lcw.errors import GaitError
from lcw.gait.design import (
    DESIGN_PREDICTION,
    Gait,
    GaitParameters,
    Margins,
    periodic_orbit,
    physical_problems,
)
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.walker import Walker

PLANNING_MARGINS = Margins(torque=10.0, friction=0.1, normal_force=10.0, lift_off=0.02, approach_rate=0.1)
"""The margins of the family's orbits by default: those the RHC plans with (:mod:`lcw.rhc.constraints`),
and a lift-off speed of 0.02 m/s."""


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
