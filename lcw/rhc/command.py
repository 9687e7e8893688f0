"""Walking speed on command: which orbit of the gait family each step aims at.

A :class:`SpeedSchedule` gives the commanded speed from given steps on (``0:0.6,8:1.0,16:0.8``). The
walker starts on the first speed's orbit. At every step the RHC aims at one orbit of the family
(:class:`lcw.gait.GaitFamily`): its S1^f, S2^f and step time (:meth:`lcw.rhc.RHCController.retarget`).
A change of the commanded speed larger than one step can absorb goes through intermediate orbits of the
family: the speed aimed at moves towards the command as far as the RHC's first decision of the step is
predicted to land on the orbit aimed at, and by at most :attr:`SpeedRamp.max_change` per step
(:meth:`SpeedRamp.choose`). A step of a change that does not land in its orbit's own step time may take
longer, its duration held towards the previous step's (:attr:`SpeedRamp.step_time_holds`,
:meth:`lcw.rhc.RHCController.retime`): it still ends on the orbit aimed at, and the next step walks it.

:class:`SpeedCommandedRHC` is the RHC with its command: a controller of the simulator that, at each step's
start, retargets the RHC to the step's orbit and then decides as the RHC does.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.gait import Gait
from lcw.planning.tracking import TrackingLaw
from lcw.planning.virtual import PathLaw
from lcw.rhc.controller import RHCController
from lcw.rhc.records import DecisionRecord
from lcw.rhc.state import RHCLog
from lcw.sim import CheckInstants


@dataclass(frozen=True)
class SpeedSchedule:
    """The commanded walking speed: ``speed`` from ``step`` on, for each entry.

    Attributes:
        entries: ((step, speed m/s), ...), steps integers strictly increasing from 0, speeds finite > 0.
    """

    entries: tuple[tuple[int, float], ...]

    def __post_init__(self) -> None:
        e = self.entries
        if not e:
            raise ControllerError("a speed schedule needs at least one STEP:SPEED entry")
        for k, (step, speed) in enumerate(e):
            if not isinstance(step, int) or isinstance(step, bool) or step < 0:
                raise ControllerError(
                    f"speed schedule entry {k}: the step must be an integer >= 0, got {step!r}"
                )
            if not (isinstance(speed, (int, float)) and math.isfinite(speed) and speed > 0):
                raise ControllerError(f"speed schedule entry {k}: the speed must be > 0 m/s, got {speed!r}")
        if e[0][0] != 0:
            raise ControllerError(
                f"a speed schedule starts at step 0 (the orbit walked from the start), got step {e[0][0]}"
            )
        steps = [s for s, _ in e]
        for a, b in zip(steps, steps[1:], strict=False):
            if b <= a:
                raise ControllerError(f"speed schedule steps must increase: step {b} follows step {a}")

    @classmethod
    def parse(cls, text: str) -> SpeedSchedule:
        """From ``"STEP:SPEED,STEP:SPEED,..."`` (e.g. ``"0:0.6,8:1.0,16:0.8"``; speeds in m/s)."""
        entries = []
        for k, item in enumerate(str(text).split(",")):
            parts = item.strip().split(":")
            if len(parts) != 2:
                raise ControllerError(
                    f"speed schedule entry {k} {item.strip()!r} is not STEP:SPEED (e.g. 8:1.0)"
                )
            try:
                step, speed = int(parts[0]), float(parts[1])
            except ValueError:
                raise ControllerError(
                    f"speed schedule entry {k} {item.strip()!r}: "
                    "STEP must be an integer and SPEED a number of m/s"
                ) from None
            entries.append((step, speed))
        return cls(tuple(entries))

    @classmethod
    def constant(cls, speed: float) -> SpeedSchedule:
        """``speed`` (m/s) from the start on."""
        return cls(((0, float(speed)),))

    @property
    def speeds(self) -> tuple[float, ...]:
        """Every commanded speed (m/s)."""
        return tuple(float(v) for _, v in self.entries)

    def commanded(self, step: int) -> float:
        """The commanded speed at ``step`` (m/s)."""
        speed = self.entries[0][1]
        for s, v in self.entries:
            if s <= step:
                speed = v
        return float(speed)

    def text(self) -> str:
        """The schedule as ``STEP:SPEED,...``."""
        return ",".join(f"{s}:{v:g}" for s, v in self.entries)


Preview = Callable[[float], DecisionRecord]
"""``speed (m/s) -> the first decision of the coming step aiming at the family's orbit at that speed``
(:meth:`lcw.rhc.RHCController.preview`)."""

TimedPreview = Callable[[float, "float | None"], DecisionRecord]
"""``(speed m/s, step time s or None) -> the first decision of the coming step aiming at the family's orbit at
that speed, lasting that long (None: the orbit's t_f)`` (:meth:`lcw.rhc.RHCController.preview`)."""


@dataclass(frozen=True)
class SpeedRamp:
    """The speed aimed at moves towards the command by at most ``max_change`` per step, as far as one step
    absorbs: of the speeds ``previous + k resolution`` towards the command (and the command itself), the
    farthest whose first decision (:meth:`lcw.rhc.RHCController.preview`) is predicted to land on its orbit
    (no failed decision, predicted torso error <= ``tolerance``); if none is, the one of least predicted torso
    error (the decisions later in the step and the next steps correct the rest), and if every decision fails,
    the speed aimed at stays. Every speed in between is an orbit of the family.

    A step of a change lasts the orbit's own t_f, or, where that does not land, a step time held towards the
    previous step's (``step_time_holds``): the step still ends on the orbit aimed at (its S2^f and S1^f), but
    the hips have longer to move the torso. From the 0.8 m/s orbit a step of the orbit's own duration lands
    up to 0.875 m/s; lasting as long as the previous step, up to 1.1 m/s (docs/concepts/gait.md).

    Attributes:
        max_change: largest change of the speed aimed at from one step to the next (m/s), > 0.
        resolution: spacing of the speeds tried (m/s), in (0, max_change].
        tolerance: the predicted torso error (RMS over (q3, dq3), rad and rad/s) below which a step counts as
            landing on its orbit, > 0.
        step_time_holds: the fractions h tried, in this order, after the orbit's own t_f, for a step of a
            change: it lasts ``t_f + h (t_prev - t_f)`` (s), t_prev the previous step's duration; each in
            (0, 2] (dimensionless; 1: as long as the previous step); () : always the orbit's own t_f.
    """

    max_change: float = 0.4
    resolution: float = 0.025
    tolerance: float = 1e-4
    step_time_holds: tuple[float, ...] = (0.5, 1.0)

    def __post_init__(self) -> None:
        for name in ("max_change", "resolution", "tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ControllerError(f"SpeedRamp.{name} must be > 0, got {v!r}")
        if self.resolution > self.max_change:
            raise ControllerError(
                f"SpeedRamp.resolution {self.resolution} m/s must not exceed max_change {self.max_change} m/s"
            )
        holds = self.step_time_holds
        if not isinstance(holds, tuple) or not all(
            isinstance(h, (int, float)) and math.isfinite(h) and 0.0 < h <= 2.0 for h in holds
        ):
            raise ControllerError(
                f"SpeedRamp.step_time_holds must be a tuple of fractions in (0, 2], got {holds!r}"
            )

    def candidates(self, previous: float, commanded: float) -> list[float]:
        """The speeds tried after a step that aimed at ``previous``, the farthest first (m/s)."""
        change = commanded - previous
        if change == 0.0:
            return [float(commanded)]
        span = min(abs(change), self.max_change)
        n = max(1, math.ceil(span / self.resolution - 1e-9))
        out = [
            round(previous + math.copysign(min(span, k * self.resolution), change), 9)
            for k in range(n, 0, -1)
        ]
        if abs(change) <= self.max_change + 1e-12:
            out[0] = float(commanded)
        return out

    def step_times(self, step_time: float, previous: float) -> list[float | None]:
        """The durations tried for a step towards an orbit of t_f = ``step_time`` after a step of ``previous``
        (s): None (the orbit's own), then each hold (module doc), the ones equal to t_f left out."""
        out: list[float | None] = [None]
        for h in self.step_time_holds:
            t = step_time + h * (previous - step_time)
            if abs(t - step_time) > 1e-9 and 0.0 < t <= 3.0 and t not in out:
                out.append(t)
        return out

    def planned(self, previous: float, commanded: float, preview: Preview) -> float:
        """The speed the coming step aims at, every step lasting its orbit's t_f (class doc)."""
        return self.choose(previous, commanded, lambda v, _t: preview(v), lambda _v: [None])[0]

    def choose(
        self,
        previous: float,
        commanded: float,
        preview: TimedPreview,
        durations: Callable[[float], Sequence[float | None]],
    ) -> tuple[float, float | None]:
        """(speed m/s, step time s or None for the orbit's t_f) of the coming step (class doc): for each
        speed, the farthest first, each of ``durations(speed)`` (e.g. :meth:`step_times`) in order."""
        options = self.candidates(previous, commanded)
        if len(options) == 1 and options[0] == previous:
            return previous, None
        standing = []
        for v in options:
            for k, t in enumerate(durations(v)):
                record = preview(v, t)
                if not record.failed and record.predicted_error <= self.tolerance:
                    return v, t
                if not record.failed:
                    standing.append((record.predicted_error, k, v, t))
        if not standing:
            return previous, None
        _, _, v, t = min(standing, key=lambda c: c[:3])
        return v, t


class SpeedCommandedRHC:
    """The RHC walking a speed schedule (module doc).

    Args:
        rhc: the controller, built on the orbit of the schedule's first speed.
        schedule: the commanded speeds.
        gait_at: ``speed (m/s) -> Gait``, the family's orbit at that speed on the RHC's model.
        ramp: how the speed aimed at follows the command.

    Attributes:
        planned: the speed each step so far aimed at (m/s); ``commanded``: the commanded speed of each;
            ``durations``: the step time each was planned with (s; the orbit's t_f but on steps of a change
            held towards the previous step's, :class:`SpeedRamp`).
    """

    def __init__(
        self, rhc: RHCController, schedule: SpeedSchedule, gait_at: Callable[[float], Gait], ramp: SpeedRamp
    ) -> None:
        self.rhc, self.schedule, self.ramp = rhc, schedule, ramp
        self._gait_at = gait_at
        self._gaits: dict[float, Gait] = {schedule.speeds[0]: rhc.model.gait}
        self.planned: list[float] = []
        self.commanded: list[float] = []
        self.durations: list[float] = []

    def gait(self, speed: float) -> Gait:
        """The family's orbit at ``speed`` (m/s), designed once per speed."""
        if speed not in self._gaits:
            self._gaits[speed] = self._gait_at(speed)
        return self._gaits[speed]

    def step_gait(self, step: int) -> Gait:
        """The orbit step ``step`` aimed at."""
        return self.gait(self.planned[step])

    def step_target(self, step: int) -> tuple[float, float, np.ndarray]:
        """(commanded speed m/s, speed aimed at m/s, the post-impact torso target S1^f of the orbit aimed at)
        of step ``step``."""
        return (
            self.commanded[step],
            self.planned[step],
            np.asarray(self.step_gait(step).torso_post, dtype=float),
        )

    # ------------------------------------------------------------------ the controller protocol
    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """A new step: retarget the RHC to the step's orbit, then its first decision."""
        step = len(self.planned)
        commanded = self.schedule.commanded(step)
        planned, step_time = commanded, None
        if step > 0:
            last = self.rhc.step_time  # the step just walked
            planned, step_time = self.ramp.choose(
                self.planned[-1],
                commanded,
                lambda v, tf: self.rhc.preview(self.gait(v), t, q, dq, tf),
                lambda v: self.ramp.step_times(self.gait(v).step_time, last),
            )
            if planned != self.planned[-1]:
                self.rhc.retarget(self.gait(planned), step_time)
            elif last != self.rhc.model.gait.step_time:  # back to the orbit's own timing
                self.rhc.retime(self.rhc.model.gait.step_time)
        self.planned.append(planned)
        self.commanded.append(commanded)
        self.durations.append(self.rhc.model.step_time)
        self.rhc.start_step(t, q, dq)

    def touchdown(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        self.rhc.touchdown(t, q, dq)

    def next_update(self, t: float) -> float | None:
        return self.rhc.next_update(t)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        self.rhc.update(t, q, dq)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self.rhc.torque(t, q, dq)

    def law(self, t: float) -> TrackingLaw | PathLaw | None:
        return self.rhc.law(t)

    def checks(self, t: float) -> CheckInstants | None:
        return self.rhc.checks(t)

    # ------------------------------------------------------------------ the RHC's records
    @property
    def log(self) -> RHCLog:
        """The RHC's records (:class:`lcw.rhc.RHCLog`)."""
        return self.rhc.log
