"""When the RHC decides: the decision instants of eq. (13), and the check instants of its supervisors.

Decision instants ``tau_k^i = t_k + i tau_c``, ``i = 0 .. N_c - 1``, ``tau_c = t_f / N_c``, with t_k the
start of step k. Past the last one, the instants continue every tau_c beyond the planned impact without
deciding anything: if the impact comes late they keep the simulator's integration segments short.

A supervisor that watches the walker between decisions (:class:`lcw.rhc.EventTrigger`,
:class:`lcw.rhc.PlanCheck`) asks for check instants every ``interval`` s since the step's start; the
schedule merges them with the decision instants. A supervisor that acts on a step outlasting its plan
(:class:`lcw.rhc.OverdueStep`) asks for an instant ``delay`` s past the planned impact, where the simulator
calls the controller whatever the legs do. A step whose duration a supervisor changed
(:class:`lcw.rhc.StepExtension`) takes the instants of the new duration's schedule for its rest.
"""

from __future__ import annotations

import math

import numpy as np

from lcw.planning.tracking import TrackingLaw

MAX_STEP_TIME = 3.0
"""The longest a present step may last (s): :meth:`lcw.rhc.RHCController.retime`, and a step's change by a
:class:`lcw.rhc.StepExtension` (a longer preview beyond it is not made)."""


def legs_off_reference(
    law: TrackingLaw, t: float, q: np.ndarray, dq: np.ndarray, threshold: tuple[float, float]
) -> bool:
    """|z2 - z2_ref| or |dz2 - dz2_ref| (largest over the legs) above ``threshold`` (rad, rad/s), for the leg
    reference the law tracks at t."""
    z, v, _ = law.reference_state(t)
    ez, ev = threshold
    return bool(
        abs(q[0] - z[0]) > ez or abs(q[1] - z[1]) > ez or abs(dq[0] - v[0]) > ev or abs(dq[1] - v[1]) > ev
    )


class DecisionSchedule:
    """The instants of a step (module doc): its duration ``step_time`` t_f (s), N_c = ``decisions``, and the
    check ``intervals`` (s) in between."""

    def __init__(
        self,
        step_time: float,
        decisions: int,
        intervals: tuple[float, ...] = (),
        overdue: tuple[float, ...] = (),
    ) -> None:
        self.t_f = float(step_time)
        self.tau_c = self.t_f / decisions
        self.intervals = tuple(intervals)
        self.overdue = tuple(sorted(overdue))

    def overdue_after(self, t: float, t_k: float) -> float:
        """The first instant ``t_k + t_f + delay`` after t of the ``overdue`` delays (s; inf: none)."""
        for delay in self.overdue:
            if t_k + self.t_f + delay > t + 1e-9:
                return t_k + self.t_f + delay
        return math.inf

    def next_update(self, t: float, t_k: float, i: int) -> float:
        """The next instant after t of the step that started at t_k, whose last decision was i: the next
        decision instant, or an earlier check instant before the planned impact, or an earlier instant past
        it (:meth:`overdue_after`)."""
        i = max(i + 1, int(math.floor((t - t_k) / self.tau_c + 1e-9)) + 1)
        t_decision = min(t_k + i * self.tau_c, self.overdue_after(t, t_k))
        t_next = t_decision
        for h in self.intervals:
            j = int(math.floor((t - t_k) / h + 1e-9)) + 1
            t_check = t_k + j * h
            if t_check < t_k + self.t_f - 1e-9 and t_check < t_decision - 1e-9:
                t_next = min(t_next, t_check)
        return t_next

    def checks(self, t: float, t_k: float, i: int) -> tuple[list[float], float]:
        """The instants :meth:`next_update` returns one after the other from t until the first decision
        instant after decision i (one whose :meth:`decision_index` is above i) or the first instant past the
        planned impact (:meth:`overdue_after`): (the instants before it, that instant)."""
        tau_c, intervals = self.tau_c, self.intervals
        t_last = t_k + self.t_f - 1e-9
        out: list[float] = []
        while True:  # next_update and decision_index, inline
            t_decision = t_k + max(i + 1, int(math.floor((t - t_k) / tau_c + 1e-9)) + 1) * tau_c
            t_over = self.overdue_after(t, t_k) if self.overdue else math.inf
            t_decision = min(t_decision, t_over)
            t_next = t_decision
            for h in intervals:
                t_check = t_k + (int(math.floor((t - t_k) / h + 1e-9)) + 1) * h
                if t_check < t_last and t_check < t_decision - 1e-9:
                    t_next = min(t_next, t_check)
            k = (t_next - t_k) / tau_c
            if (
                (abs(k - round(k)) <= 1e-6 and int(round(k)) > i)
                or t_next == t_over
                or (out and not t_next > out[-1])
            ):
                return out, t_next
            out.append(t_next)
            t = t_next

    def decision_index(self, t: float, t_k: float) -> int | None:
        """i if t is the decision instant tau_k^i of the step that started at t_k, else None (a check)."""
        k = (t - t_k) / self.tau_c
        return int(round(k)) if abs(k - round(k)) <= 1e-6 else None


def check_limits(
    times: np.ndarray, remaining: np.ndarray, watches: list[tuple[tuple[float, float], float]]
) -> np.ndarray:
    """The legs' tracking error (rad, rad/s) above which a supervisor may decide at each check instant of
    ``times``, with ``remaining`` s left to the planned impact there: the smallest ``threshold`` of the
    ``(threshold, min_remaining)`` watches whose ``min_remaining`` holds, inf where none does; (n, 2)."""
    limits = np.full((len(times), 2), math.inf)
    for threshold, min_remaining in watches:
        if threshold[0] < math.inf or threshold[1] < math.inf:
            on = remaining >= min_remaining
            limits[on] = np.minimum(limits[on], threshold)
    return limits
