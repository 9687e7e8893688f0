"""The post-impact section and the errors measured on it.

Just after an impact (relabeled, eq. 8) the legs satisfy q1 + q2 = 0 (the impact is the guard q1 + q2 = 0 of
:mod:`lcw.sim.hybrid`), so the post-impact section is 5-dimensional; its coordinates are
``z = (q1, q3, dq1, dq2, dq3)`` with ``q2 = -q1`` (rad, rad/s).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from lcw.sim.records import StepRecord

SECTION_NAMES = ("q1", "q3", "dq1", "dq2", "dq3")
"""Coordinates of the post-impact section (q2 = -q1 there)."""


def to_section(q: ArrayLike, dq: ArrayLike) -> np.ndarray:
    """z = (q1, q3, dq1, dq2, dq3) of a post-impact state (q1 + q2 = 0 is implied)."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    return np.array([q[0], q[2], dq[0], dq[1], dq[2]])


def from_section(z: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq) of the post-impact state with section coordinates z."""
    z = np.asarray(z, dtype=float)
    if z.shape != (5,):
        raise ValueError(f"section coordinates must have shape (5,), got {z.shape}")
    return np.array([z[0], -z[0], z[1]]), z[2:].copy()


def post_impact(record: StepRecord) -> np.ndarray:
    """The section state just after the impact that ends a step."""
    return to_section(record.q_post, record.dq_post)


def torso_error(
    q: np.ndarray | Sequence[float], dq: np.ndarray | Sequence[float], target: np.ndarray | Sequence[float]
) -> float:
    """The larger of |q3 - q3^f| (rad) and |dq3 - dq3^f| (rad/s) for the torso target (q3^f, dq3^f)."""
    return float(max(abs(q[2] - target[0]), abs(dq[2] - target[1])))


def section_error(z: np.ndarray, z_ref: np.ndarray) -> float:
    """max |z - z_ref| over the section coordinates (rad and rad/s)."""
    return float(np.max(np.abs(np.asarray(z) - np.asarray(z_ref))))


def torso_section_error(z: np.ndarray, z_ref: np.ndarray) -> float:
    """:func:`torso_error` between two section states (the torso coordinates q3, dq3 only)."""
    q, dq = from_section(z)
    return torso_error(q, dq, (z_ref[1], z_ref[4]))
