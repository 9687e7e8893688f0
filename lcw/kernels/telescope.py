"""The swing telescope's retraction from the legs' kinematics, in compiled code: the one formula shared by
the MuJoCo engine's swing clearance (:class:`lcw.engines.SwingClearance`, in its Python and its compiled
ticks) and the replay's telescopes (:func:`lcw.model.telescope.swing_retraction`).

With the legs' absolute angles (q1, q2), the leg length r and the stance telescope retracted by rho_s, a
swing leg of length r - rho puts its end at the height ``(r - rho_s) cos q1 - (r - rho) cos q2`` above the
stance leg's end. :func:`retraction` is the smallest rho >= 0 that lifts it to a given height, capped at the
telescope's range; :func:`clearance_retraction` lifts it to a clearance profile over the step, measured by
the swing foot's progress towards the planned step length, and gives the full length from there on.
"""

from __future__ import annotations

import math

from lcw.kernels import njit


@njit(cache=True, error_model="numpy")
def retraction(q1, q2, rho_stance, height, r, rho_max):  # noqa: ANN001, ANN201
    """The swing telescope's retraction (m) in [0, rho_max] that puts the swing leg's end at least
    ``height`` (m) above the stance leg's end: legs at angles q1, q2 (rad), length r (m), the stance
    telescope retracted by ``rho_stance`` (m). A swing leg within 1e-6 of horizontal (cos q2 <= 1e-6) gets
    the whole range."""
    c2 = math.cos(q2)
    if not c2 > 1e-6:
        return rho_max
    rho = (height - ((r - rho_stance) * math.cos(q1) - r * c2)) / c2
    if rho < 0.0:
        return 0.0
    if rho > rho_max:
        return rho_max
    return rho


@njit(cache=True, error_model="numpy")
def profile(s, clearance):  # noqa: ANN001, ANN201
    """The clearance profile ``clearance sin(pi s)`` (m) at the step's phase s, clipped to [0, 1]."""
    if s <= 0.0:
        return 0.0
    if s >= 1.0:
        return 0.0
    return clearance * math.sin(math.pi * s)


@njit(cache=True, error_model="numpy")
def step_progress(q1, q2, start, length, r):  # noqa: ANN001, ANN201
    """The swing foot's progress (dimensionless) from ``start`` to ``length``: its horizontal distance
    ahead of the stance foot on full-length legs, ``r (sin q1 - sin q2)`` (m), as a fraction of the way
    from the step's start (``start``, m, behind the stance foot) to the planned step length ``length`` (m);
    1 when ``length <= start``."""
    if not length > start:
        return 1.0
    return (r * (math.sin(q1) - math.sin(q2)) - start) / (length - start)


@njit(cache=True, error_model="numpy")
def clearance_retraction(
    q1: float,
    q2: float,
    dq1: float,
    dq2: float,
    lead: float,
    rho_stance: float,
    start: float,
    length: float,
    clearance: float,
    r: float,
    rho_max: float,
) -> float:
    """The swing telescope's retraction (m) that keeps the swing foot at least ``clearance sin(pi s)`` (m)
    above the stance foot's level until it reaches the planned step length, s its progress
    (:func:`step_progress` from ``start`` to ``length``, m), and 0 (full length) from there on, so that the
    foot lands on a full-length leg at the planned touchdown. Legs as in :func:`retraction`; the full length
    is asked for from the progress of the angles ``lead`` (s) ahead, ``q + lead dq`` (rates dq1, dq2 in
    rad/s), so that a servo that lags its command by ``lead`` is back at full length when the foot reaches
    the planned step length."""
    if step_progress(q1 + lead * dq1, q2 + lead * dq2, start, length, r) >= 1.0:
        return 0.0
    s = step_progress(q1, q2, start, length, r)
    return retraction(q1, q2, rho_stance, profile(s, clearance), r, rho_max)


@njit(cache=True, error_model="numpy")
def retractions(q1, q2, s, clearance, under, r, rho_max, out) -> None:  # noqa: ANN001
    """:func:`retraction` to ``clearance sin(pi s) + under`` (m) per sample, stance telescope at full
    length: out[i] from q1[i], q2[i] (rad), s[i] and under[i] (m)."""
    for i in range(q1.shape[0]):
        out[i] = retraction(q1[i], q2[i], 0.0, profile(s[i], clearance) + under[i], r, rho_max)


__all__ = ["clearance_retraction", "profile", "retraction", "retractions", "step_progress"]
