"""The swing telescope's retraction that keeps the swing foot above a clearance profile, from the legs'
kinematics (:mod:`lcw.kernels.telescope`), over the samples of a trajectory: the telescopes a replay of a
rigid-legged walk shows (the paper's telescopic-leg assumption: the swing foot does not scuff)."""

from __future__ import annotations

import numpy as np

from lcw.kernels.telescope import retractions
from lcw.model.walker import Walker


def swing_retraction(
    walker: Walker,
    q: np.ndarray,
    phase: np.ndarray | float,
    clearance: float,
    ground_under: np.ndarray | None = None,
) -> np.ndarray:
    """Swing-telescope retraction (m) that keeps the swing foot at least ``clearance sin(pi s)`` high (over
    the ground under it, ``ground_under``: its height relative to the stance foot, m; default 0).

    With the legs' absolute angles (q1, q2) and leg length r, a swing leg of length r - rho puts the foot
    at height ``r cos q1 - (r - rho) cos q2`` above the stance foot. The retraction is the smallest rho
    >= 0 that lifts it to the clearance profile, capped at the telescope range
    (:func:`lcw.kernels.telescope.retraction`). At lift-off and touch-down (s = 0, 1, on the guard
    q1 + q2 = 0) the profile and the rigid-leg height are both zero, so the retraction is zero there.

    Args:
        q: angles, shape (n, 3) or (3,) (rad). phase: step phase s, shape (n,) or scalar.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    s = np.ascontiguousarray(np.broadcast_to(np.asarray(phase, dtype=float), (n,)))
    under = np.zeros(n) if ground_under is None else np.asarray(ground_under, dtype=float)
    under = np.ascontiguousarray(np.broadcast_to(under, (n,)))
    out = np.empty(n)
    q1, q2 = np.ascontiguousarray(q[:, 0]), np.ascontiguousarray(q[:, 1])
    retractions(q1, q2, s, float(clearance), under, walker.params.r, walker.telescope_retraction, out)
    return out


__all__ = ["swing_retraction"]
