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

The simulator (:func:`lcw.sim.simulate`) integrates the continuous dynamics one segment at a time, between
two decision instants of the controller, by one of two integrators with the same events and samples:
SciPy's DOP853 on the controller's torque and the Pinocchio model (:mod:`lcw.sim.scipy_path`), or, for
the segments whose law the controller hands over, a compiled Dormand-Prince 5(4) on the point-mass model
(:mod:`lcw.sim.dopri`). Each returns a :class:`Segment`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def guard(q: np.ndarray) -> float:
    """Guard function q1 + q2: the impact is its upward zero crossing with q1 > q2 (see module doc)."""
    return float(q[0] + q[1])


def is_impact(q: np.ndarray, dq: np.ndarray) -> bool:
    """True if (q, dq) is on the guard from the right side: swing foot ahead and moving down."""
    return bool(q[0] > q[1] and dq[0] + dq[1] > 0.0)


@dataclass
class Segment:
    """One integrated segment: where it ended (s), the state there, what ended it (None, "impact", "hip",
    "torso"), its samples (times s, states, u N m, forces N; the last at t), and the integrator's counts.
    ``error`` is set (and ``t`` is where it happened) if the integration failed."""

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


def sample_times(next_sample: float, seg_end: float, dt: float, last: float) -> np.ndarray:
    """The grid ``next_sample + j dt`` after ``last`` and before ``seg_end`` (1e-12 s margins), then seg_end."""
    grid = np.arange(next_sample, seg_end, dt)
    grid = grid[(grid > last + 1e-12) & (grid < seg_end - 1e-12)]
    return np.append(grid, seg_end)


def failed_segment(t: float, x: np.ndarray, message: str) -> Segment:
    empty = np.zeros((0, 2))
    return Segment(t, x, None, np.zeros(0), np.zeros((0, 6)), empty, empty, error=message)

