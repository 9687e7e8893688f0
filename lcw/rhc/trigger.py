"""When the RHC decides: the decision instants of eq. (13), and the optional event trigger between them.

Decision instants ``tau_k^i = t_k + i tau_c``, ``i = 0 .. N_c - 1``, ``tau_c = t_f / N_c``, with t_k the
start of step k. Past the last one, the instants continue every tau_c beyond the planned impact without
deciding anything: if the impact comes late they keep the simulator's integration segments short.

With an :class:`EventTrigger`, the leg tracking error of the plan in force is also checked every
``interval`` s between the decision instants, and a decision is made at once when it exceeds the
threshold (event-triggered re-planning, e.g. after a push).

With a :class:`StepExtension`, a mid-step decision that finds no plan landing on the orbit in the time left
may lengthen or shorten the step: the instants of the rest of the step are then those of the new step's
schedule.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError, check_fields
from lcw.planning.tracking import TrackingLaw


@dataclass(frozen=True)
class EventTrigger:
    """Event-triggered re-planning (module doc).

    Attributes:
        interval: the tracking error is checked every this many s since the step's start, > 0.
        threshold: (|z2 - z2_ref| in rad, |dz2 - dz2_ref| in rad/s), largest over the two legs; an error
            above either triggers an extra decision.
        min_remaining: no event-triggered decision when less than this remains before the planned impact
            (s): a plan restarted at a disturbed (or noisy) state over a very short remaining time needs
            very large accelerations.
    """

    interval: float = 0.01
    threshold: tuple[float, float] = (0.01, 0.1)
    min_remaining: float = 0.1

    def __post_init__(self) -> None:
        checks = {
            "interval": self.interval > 0 and math.isfinite(self.interval),
            "threshold": len(self.threshold) == 2 and all(x > 0 and math.isfinite(x) for x in self.threshold),
            "min_remaining": self.min_remaining >= 0 and math.isfinite(self.min_remaining),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(f"EventTrigger.{name} out of range: {getattr(self, name)!r}")

    def fires(self, t: float, eta: float, q: np.ndarray, dq: np.ndarray, law: TrackingLaw | None) -> bool:
        """An extra decision at t (remaining time eta, s) for the measured (q, dq)."""
        return (
            law is not None
            and eta >= self.min_remaining
            and legs_off_reference(law, t, q, dq, self.threshold)
        )


@dataclass(frozen=True)
class StepExtension:
    """A longer or shorter step when a mid-step decision finds no plan landing on the orbit in the time left.

    A push backwards slows the walker: the legs must then reach the step end S2^f in the time left by
    accelerating, and the hips' reaction throws the torso back. When the plan of a mid-step decision fails or
    is predicted to miss the orbit by more than ``threshold``, the same decision is previewed with the step
    lasting ``extra`` s longer, each in turn, Gauss-Newton from p = 0 of the longer step (the step end S2^f and
    the target S1^f stay the orbit's: :meth:`lcw.rhc.RHCController.retime`); the first whose plan lands within
    ``tolerance`` is taken, else the one of least predicted error if it is below the plan's. A step's
    duration is changed at most once (after previews that all fail or do no better, the next decision tries
    again); the next step walks its planned duration again. The threshold sits above the predicted errors
    that sensor noise and model errors leave (up to 0.1 after a start on the wrong model), which the orbit's
    own duration corrects: a longer step there swings the foot lower for longer, and uphill it struck the
    ground early.

    The other way round, a torso falling forward (an unknown downhill slope: gravity tilted forward) is caught
    by stepping sooner: the step ``shorter`` s shorter is previewed first, in the same way, and kept only if
    its predicted error is below the plan's own, even a failed plan's (on an orbit whose plans fail by a
    narrow margin but land, a shorter step would leave the orbit), and only while at least ``min_remaining``
    s of the shorter step remain.

    Attributes:
        threshold: the predicted torso error (RMS over (q3, dq3), rad and rad/s) above which another step
            duration is tried, > 0.
        tolerance: the predicted torso error counted as landing, in (0, threshold].
        extra: the extensions tried, in this order (s), each in (0, 2].
        shorter: the shortenings tried before them, in this order (s), each in (0, 1); () for none.
        min_remaining: a shortening is not tried when less than this would remain of the shorter step (s), > 0.
    """

    threshold: float = 0.3
    tolerance: float = 1e-2
    extra: tuple[float, ...] = (0.1, 0.2, 0.3, 0.4)
    shorter: tuple[float, ...] = (0.1,)
    min_remaining: float = 0.1

    def __post_init__(self) -> None:
        def positive(v: object) -> bool:
            return isinstance(v, (int, float)) and math.isfinite(v) and v > 0

        e, c = self.extra, self.shorter
        check_fields(
            self,
            {
                "threshold": positive(self.threshold),
                "tolerance": positive(self.tolerance) and self.tolerance <= self.threshold,
                "extra": isinstance(e, tuple) and len(e) > 0 and all(positive(x) and x <= 2.0 for x in e),
                "shorter": isinstance(c, tuple) and all(positive(x) and x < 1.0 for x in c),
                "min_remaining": positive(self.min_remaining),
            },
        )

    def changes(self, remaining: float) -> list[float]:
        """The changes of the step's duration to preview (s, - shorter) with ``remaining`` s left of it."""
        return [-x for x in self.shorter if remaining - x >= self.min_remaining] + list(self.extra)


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
    """The decision instants of a step (module doc): ``t_f`` (s), N_c = ``decisions``, and the trigger's
    check instants in between."""

    def __init__(self, step_time: float, decisions: int, trigger: EventTrigger | None) -> None:
        self.t_f = float(step_time)
        self.tau_c = self.t_f / decisions
        self.trigger = trigger

    def next_update(self, t: float, t_k: float, i: int) -> float:
        """The next instant after t of the step that started at t_k, whose last decision was i."""
        i = max(i + 1, int(math.floor((t - t_k) / self.tau_c + 1e-9)) + 1)
        t_next = t_k + i * self.tau_c
        if self.trigger is not None:
            h = self.trigger.interval
            j = int(math.floor((t - t_k) / h + 1e-9)) + 1
            t_check = t_k + j * h
            if t_check < t_k + self.t_f - 1e-9 and t_check < t_next - 1e-9:
                return t_check
        return t_next

    def decision_index(self, t: float, t_k: float) -> int | None:
        """i if t is the decision instant tau_k^i of the step that started at t_k, else None (a check)."""
        k = (t - t_k) / self.tau_c
        return int(round(k)) if abs(k - round(k)) <= 1e-6 else None
