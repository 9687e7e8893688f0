"""The supervisors of the RHC: parts that act around its decisions, one interface (:class:`Supervisor`).

A supervisor is a frozen settings object in :attr:`lcw.rhc.RHCSettings.supervisors`. The controller asks
each, in the order of that list:

- for the check instants it wants between decision instants (:meth:`Supervisor.check_interval`), and past
  the planned impact of a step that outlasts its plan (:meth:`Supervisor.overdue_delay`);
- at such an instant, whether to decide now (:meth:`Supervisor.between`), e.g. after a push
  (:class:`lcw.rhc.EventTrigger`, :class:`lcw.rhc.PlanCheck`), and what that depends on
  (:meth:`Supervisor.watch`: a threshold on the legs' tracking error), so that the compiled integrator
  passes the check instants where it would not decide without calling the controller;
- for the predicted torso error at which a decision may stop (:meth:`Supervisor.stop_error`,
  :class:`lcw.rhc.OnPlan`);
- to review a decision just made (:meth:`Supervisor.review`): keep it, make it again another way
  (:class:`lcw.rhc.StepExtension`), or hand the step to another law (:class:`lcw.rhc.PathRescue`).

A decision is a :class:`Request` turned into an :class:`Outcome` by :meth:`Planner.decide`; the controller
(a :class:`Planner`) keeps the outcome's state and logs its record. Since states are values, a supervisor
previews a decision by deciding from a state and dropping what it does not keep.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import ClassVar, Protocol, runtime_checkable

import numpy as np

from lcw.errors import check_fields
from lcw.model.walker import Walker
from lcw.planning.tracking import Tracker
from lcw.planning.virtual import OrbitPath
from lcw.rhc.records import DecisionRecord, Touchdown
from lcw.rhc.state import RHCLog, RHCState


@dataclass(frozen=True)
class Watch:
    """What a supervisor's :meth:`Supervisor.between` watches: it decides at a check instant t only if the
    legs are off the reference of the tracking law in force by more than ``threshold``
    (:func:`lcw.rhc.schedule.legs_off_reference`) and ``t_k + step_time - t >= min_remaining`` (at least that
    long is left before the planned impact). The controller hands this to the simulator
    (:class:`lcw.sim.CheckInstants`), whose compiled integrator then calls it only at the instants where the
    condition holds.

    Attributes:
        threshold: (|z2 - z2_ref| in rad, |dz2 - dz2_ref| in rad/s), largest over the two legs, each >= 0;
            (inf, inf) (the default, :data:`NEVER`): it never decides between decision instants.
        min_remaining: s, >= 0.
    """

    threshold: tuple[float, float] = (math.inf, math.inf)
    min_remaining: float = 0.0

    def __post_init__(self) -> None:
        t = self.threshold
        checks = {
            "threshold": isinstance(t, tuple)
            and len(t) == 2
            and all(isinstance(x, (int, float)) and x >= 0.0 for x in t),
            "min_remaining": self.min_remaining >= 0.0 and math.isfinite(self.min_remaining),
        }
        check_fields(self, checks)


NEVER = Watch()
"""The watch of a supervisor that never decides between decision instants."""


@dataclass(frozen=True)
class Request:
    """A decision to make.

    Attributes:
        t: its time (s).
        q, dq: the state it plans from (rad, rad/s; the state estimate's, :mod:`lcw.rhc.estimation.state`).
        first: the first decision of a step.
        measured: the measured state (q, dq) it was asked at.
        legs_offset: how far the measured legs were from the planning state's (largest |z2 - z2'| in rad,
            |dz2 - dz2'| in rad/s).
        warm: Gauss-Newton starts from the plan in force (else from p = 0).
        tolerance: the predicted torso error at which Gauss-Newton stops (None: the solver's tolerance;
            :class:`lcw.rhc.OnPlan`).
        preview: a supervisor's preview (no instrumentation hook sees it).
        touchdown: at the first decision of a step that started after an impact that lasted, that impact
            (:class:`lcw.rhc.records.Touchdown`); None otherwise.
    """

    t: float
    q: np.ndarray
    dq: np.ndarray
    first: bool
    measured: tuple[np.ndarray, np.ndarray]
    legs_offset: tuple[float, float] = (0.0, 0.0)
    warm: bool = True
    tolerance: float | None = None
    preview: bool = False
    touchdown: Touchdown | None = None

    def as_preview(self) -> Request:
        """The same decision previewed by a supervisor: from p = 0, to the solver's tolerance."""
        return dataclasses.replace(self, warm=False, tolerance=None, preview=True)


@dataclass(frozen=True)
class Outcome:
    """A decision made.

    Attributes:
        request: what was asked.
        before: the state it was made from; state: the state after it.
        record: its record (None: nothing was decided, the planned impact has passed).
        kept: the record joins the log's decisions (a supervisor may make a decision and forget it).
    """

    request: Request
    before: RHCState
    state: RHCState
    record: DecisionRecord | None
    kept: bool = True


class SupervisedModel(Protocol):
    """What a supervisor reads of the controller's model (:class:`lcw.rhc.RHCModel`), read-only."""

    @property
    def walker(self) -> Walker:
        """The controller's model walker."""

    @property
    def step_time(self) -> float:
        """The planned duration of a step (s)."""

    @property
    def u_max(self) -> float:
        """The torque bound of the plans (N m)."""

    @property
    def tracker(self) -> Tracker:
        """The legs' tracking, whose contact limits a law of a supervisor may keep too."""

    def orbit_path(self, degree: int) -> OrbitPath:
        """The designed orbit's path, as polynomials of the stance angle of ``degree``."""

    def energy_surplus(self, q: np.ndarray, dq: np.ndarray, degree: int) -> float:
        """The walker's energy at (q, dq) above the orbit's at the same stance angle (J)."""


class Planner(Protocol):
    """What a supervisor sees of the controller (:class:`lcw.rhc.RHCController`)."""

    state: RHCState
    log: RHCLog

    @property
    def model(self) -> SupervisedModel:
        """The controller's model (read-only here: a supervisor does not replace it)."""

    @property
    def step_time(self) -> float:
        """The present step's duration (s)."""

    def request(
        self,
        state: RHCState,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        *,
        first: bool = False,
        early: bool = False,
    ) -> tuple[RHCState, Request]:
        """The decision at t for the measured (q, dq) from ``state``: the state with the state estimate's
        belief, and the request planning from its estimate (``early``: between decision instants, solved to
        the solver's tolerance)."""

    def decide(self, state: RHCState, request: Request) -> Outcome:
        """The decision of ``request`` from ``state`` (:func:`lcw.rhc.decision.decide`)."""

    def review(self, outcome: Outcome) -> Outcome:
        """``outcome`` after every supervisor's review, in the order of the settings."""


@runtime_checkable
class Supervisor(Protocol):
    """A part that acts around the RHC's decisions (module doc); :class:`SupervisorBase` gives every method a
    default that does nothing. ``name`` names it in overrides (``--set NAME.FIELD=VALUE``)."""

    name: ClassVar[str]

    def check_interval(self) -> float | None:
        """The interval (s) of the check instants it wants between decision instants (None: none)."""

    def overdue_delay(self) -> float | None:
        """The delay (s) past the planned impact at which it wants to be asked (:meth:`between`) if the step
        has not ended (None: none)."""

    def stop_error(self, *, first: bool, planned: float | None) -> float | None:
        """The predicted torso error at which a decision may stop (None: no say), for a decision that is the
        first of a step or not, with the error ``planned`` by the present step's last decision (None: none
        to compare with, e.g. a decision made between instants)."""

    def between(self, rhc: Planner, *, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """At a check instant t with the measured (q, dq): the outcome of a decision made now, or None."""

    def watch(self) -> Watch | None:
        """What :meth:`between` watches (:class:`Watch`): it returns None wherever the watch's condition does
        not hold; None: it may decide at any check instant (the simulator then calls the controller at every
        one)."""

    def review(self, rhc: Planner, outcome: Outcome) -> Outcome:
        """A decision just made (the first of a step, ``outcome.request.first``, or a later one), kept as it
        is or replaced."""


class SupervisorBase:
    """The defaults of :class:`Supervisor`: no check instants, no say on the stop, no decision between
    instants (and a watch that says so), every decision kept as it is."""

    name: ClassVar[str] = "supervisor"

    def check_interval(self) -> float | None:
        """No check instants."""
        return None

    def overdue_delay(self) -> float | None:
        """No instant past the planned impact."""
        return None

    def stop_error(self, *, first: bool, planned: float | None) -> float | None:
        """No say on the stop."""
        return None

    def between(self, rhc: Planner, *, t: float, q: np.ndarray, dq: np.ndarray) -> Outcome | None:
        """No decision between instants."""
        return None

    def watch(self) -> Watch | None:
        """:data:`NEVER` with this class's :meth:`between`, which never decides; None (any check instant)
        for a subclass that overrides :meth:`between` and not this."""
        return NEVER if type(self).between is SupervisorBase.between else None

    def review(self, rhc: Planner, outcome: Outcome) -> Outcome:
        """The decision kept as it is."""
        return outcome
