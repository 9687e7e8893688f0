"""The hybrid walking system: continuous dynamics, guard, reset map; and one integrated segment of it.

Hybrid parts (state layout in :mod:`lcw.model`):

- continuous dynamics: single support, eq. (1), stance foot pinned, ``ddq = M^-1 (S u - N - G)``;
- guard: the swing foot reaches the ground moving downward, ahead of the stance foot. For |q| < pi/2
  the swing foot height ``r (cos q1 - cos q2)`` vanishes ahead of the stance foot (q1 > q2) exactly
  when ``q1 + q2 = 0``, and it moves down exactly when ``q1 + q2`` increases; the guard function is
  therefore ``q1 + q2`` crossing zero upward with ``q1 > q2``. The swing foot also passes through the
  ground level near mid-stance (rigid legs would scuff); the telescopic swing leg retracts there, which
  is the paper's telescopic-leg assumption, so that crossing is not an impact;
- reset map: the impact of eq. (7) and the relabeling of eq. (8) (:meth:`lcw.model.Walker.impact`).

**A controller's switching surface.** The guard above is :class:`FootContact`, the default. A controller
may declare its own (``controller.guard``, a :class:`Guard`): the HZD controller of Grizzle et al. (2001)
switches when the stance leg reaches the step angle, :class:`StanceAngle`. Its outputs hold the swing
leg at the mirror image of the stance leg, q1 + q2 = 0, so the (retracted, telescopic) swing leg's full
length ends at ground level all through the step: the physical crossing is a graze, without a sign change
to detect. Either guard is one function ``value(q, r)`` whose upward zero crossing with q1 > q2 (after the
step's first microsecond) is the impact, on both integrators; at the impact the simulator checks that the
swing foot is within the guard's ``tolerance`` of the ground, and the impact's physical checks (impulse up,
within the friction cone, trailing foot lifting off) are the same for every guard.

The simulator (:func:`lcw.sim.simulate`) integrates the continuous dynamics one segment at a time, between
two decision instants of the controller, by one of two integrators with the same events and samples:
SciPy's DOP853 on the controller's torque and the Pinocchio model (:mod:`lcw.sim.scipy_path`), or, for
the segments whose law the controller hands over, a compiled Dormand-Prince 5(4) on the point-mass model
(:mod:`lcw.sim.dopri`). Each returns a :class:`Segment`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lcw.errors import ControllerError


def guard(q: np.ndarray) -> float:
    """Guard function q1 + q2: the impact is its upward zero crossing with q1 > q2 (see module doc)."""
    return float(q[0] + q[1])


def swing_foot_height(q: np.ndarray, r: float) -> float:
    """Height of the swing leg's end above the ground at full length r (m): ``r (cos q1 - cos q2)``."""
    return r * (math.cos(q[0]) - math.cos(q[1]))


class Guard(Protocol):
    """The switching surface of a step: the impact is the first upward zero crossing of :meth:`value` with the
    swing foot ahead of the stance foot (q1 > q2), after the step's first microsecond."""

    @property
    def tolerance(self) -> float:
        """At the impact the swing foot is within this distance of the ground (m); the simulator checks it."""

    def value(self, q: np.ndarray, r: float) -> float:
        """The guard function at the configuration q (rad) of a walker with legs of length r (m)."""

    def kernel_args(self) -> np.ndarray | None:
        """(kind, angle rad, tolerance m) for the compiled integrator
        (:func:`lcw.sim.dopri.integrate_segment`): kind 0 is :class:`FootContact`, 1 :class:`StanceAngle`;
        None if the guard has no compiled form (its steps are then integrated by SciPy)."""


@dataclass(frozen=True)
class FootContact:
    """The default guard: the swing foot reaches the ground moving down, ahead of the stance foot
    (module doc): ``value = q1 + q2`` (rad)."""

    tolerance: float = 1e-9

    def value(self, q: np.ndarray, r: float) -> float:
        return float(q[0] + q[1])

    def kernel_args(self) -> np.ndarray:
        return np.array([0.0, 0.0, self.tolerance])


@dataclass(frozen=True)
class StanceAngle:
    """The switching surface q1 = ``angle`` of a controller that keeps the swing foot at the ground's level
    (Grizzle, Abba & Plestan 2001: the swing leg extends and touches down when the stance leg reaches the step
    angle). With h the swing foot's height (:func:`swing_foot_height`) and ``tol`` = ``tolerance``, the step
    ends at the first of

    - q1 reaching ``angle`` (upward) with |h| <= tol: the switch (on the zero dynamics, h = 0 there);
    - after q1 has passed ``angle`` with the foot higher than tol (e.g. a push lifted it): h coming down to
      tol, the late touchdown;
    - before q1 reaches ``angle``: h going below -tol ahead of the stance foot, the early touchdown (the foot
      hits the ground; it never goes through it).

    as the upward zero crossing of ``value = max(min(q1 - angle, (tol - h) / r), (-tol - h) / r)`` (rad).

    Attributes:
        angle: the stance-leg angle q1 of the switch (rad), in (0, pi/2).
        tolerance: how far from the ground the foot may be at the impact (m), > 0: the telescopic swing leg
            takes up this much at touchdown (and its retraction this much before the switch).
    """

    angle: float
    tolerance: float = 1e-3

    def __post_init__(self) -> None:
        if not (math.isfinite(self.angle) and 0.0 < self.angle < math.pi / 2):
            raise ControllerError(f"StanceAngle.angle must be in (0, pi/2) rad, got {self.angle} rad")
        if not (math.isfinite(self.tolerance) and self.tolerance > 0.0):
            raise ControllerError(f"StanceAngle.tolerance must be > 0 m, got {self.tolerance} m")

    def value(self, q: np.ndarray, r: float) -> float:
        h = swing_foot_height(q, r)
        return max(min(q[0] - self.angle, (self.tolerance - h) / r), (-self.tolerance - h) / r)

    def kernel_args(self) -> np.ndarray:
        return np.array([1.0, self.angle, self.tolerance])


DEFAULT_GUARD = FootContact()
"""The guard of a controller that declares none."""


def guard_of(controller: object) -> Guard:
    """The controller's ``guard`` attribute, or :data:`DEFAULT_GUARD`."""
    return getattr(controller, "guard", None) or DEFAULT_GUARD


def is_impact(q: np.ndarray, dq: np.ndarray) -> bool:
    """True if (q, dq) is on the guard from the right side: swing foot ahead and moving down."""
    return bool(q[0] > q[1] and dq[0] + dq[1] > 0.0)


@dataclass
class Segment:
    """One integrated segment: where it ended (s), the state there, what ended it (None, "impact", "hip",
    "torso", or "check": a check instant whose condition holds, :class:`lcw.sim.CheckInstants`), its samples
    (times s, states, u N m, forces N; the last at t), and the integrator's counts. ``error`` is set (and
    ``t`` is where it happened) if the integration failed. ``next_sample``: where the sample grid of the
    next segment starts (s), None: after the segment's last sample before its end."""

    t: float
    x: np.ndarray
    ended_by: str | None
    sample_t: np.ndarray
    sample_x: np.ndarray
    sample_u: np.ndarray
    sample_force: np.ndarray
    evaluations: int = 0
    steps: int = 0
    error: str | None = None
    next_sample: float | None = None


def sample_times(next_sample: float, seg_end: float, dt: float, last: float) -> np.ndarray:
    """The grid ``next_sample + j dt`` after ``last`` and before ``seg_end`` (1e-12 s margins), then
    seg_end."""
    grid = np.arange(next_sample, seg_end, dt)
    grid = grid[(grid > last + 1e-12) & (grid < seg_end - 1e-12)]
    return np.append(grid, seg_end)


def failed_segment(t: float, x: np.ndarray, message: str) -> Segment:
    empty = np.zeros((0, 2))
    return Segment(t, x, None, np.zeros(0), np.zeros((0, 6)), empty, empty, error=message)
