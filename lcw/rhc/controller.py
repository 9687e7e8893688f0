"""The receding-horizon controller of section 5 (eqs. 11-20), an :class:`lcw.sim.LawController`.

The controller is a wiring of parts: its model (:class:`lcw.rhc.RHCModel`, what the gait and the settings
fix), its state (:class:`lcw.rhc.RHCState`, what changes during a step) and its log
(:class:`lcw.rhc.RHCLog`, the records). The simulator calls :meth:`RHCController.start_step` after each
impact (decision i = 0) and :meth:`RHCController.update` at each later instant
:meth:`RHCController.next_update` returns (:mod:`lcw.rhc.schedule`). At a decision instant the state
estimate (:attr:`lcw.rhc.RHCSettings.state`) gives the state to plan from, the decision
(:func:`lcw.rhc.decision.decide`) the new plan, and the supervisors (:attr:`lcw.rhc.RHCSettings.supervisors`)
review it; at a check instant between decision instants the supervisors may decide at once. Between
decisions the legs track the plan's reference (:class:`lcw.planning.TrackingLaw`, handed to the simulator
by :meth:`RHCController.law`), or a supervisor's law holds the rest of the step (:class:`lcw.rhc.PathRescue`).
The check instants come with what the supervisors watch there (:meth:`RHCController.checks`), so that the
compiled integrator calls :meth:`RHCController.update` only at those where a supervisor may decide.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from lcw.errors import ControllerError
from lcw.gait import Gait
from lcw.model.walker import Walker
from lcw.planning.reference import Reference
from lcw.planning.tracking import TrackingLaw
from lcw.planning.virtual import PathLaw
from lcw.rhc.decision import Hook, decide
from lcw.rhc.model import RHCModel
from lcw.rhc.records import Belief, DecisionRecord, Plan
from lcw.rhc.schedule import check_limits
from lcw.rhc.settings import RHCSettings
from lcw.rhc.state import RHCLog, RHCState
from lcw.rhc.supervisors import Outcome, Request, Watch
from lcw.sim import CheckInstants


class RHCController:
    """Receding-horizon controller (section 5) for a designed gait (module doc).

    Attributes:
        model: the :class:`lcw.rhc.RHCModel`; state: the :class:`lcw.rhc.RHCState`; log: the
            :class:`lcw.rhc.RHCLog` (``log.decisions``: one :class:`lcw.rhc.DecisionRecord` per decision).
        on_decision: callables ``(problem, start P)`` called at the start of each decision's Gauss-Newton
            (for instrumentation, e.g. re-solving the same problems with another solver; not the previews
            of a supervisor).
    """

    def __init__(self, walker: Walker, gait: Gait, settings: RHCSettings | None = None) -> None:
        self.model = RHCModel.build(walker, gait, settings or RHCSettings())
        self.state = self.model.initial_state()
        self.log = RHCLog()
        self.on_decision: list[Hook] = []
        self._watches: tuple[RHCSettings | None, list[Watch | None]] = (None, [])

    @property
    def settings(self) -> RHCSettings:
        """The controller's settings."""
        return self.model.settings

    @property
    def plan(self) -> Plan | None:
        """The plan in force."""
        return self.state.plan

    @property
    def belief(self) -> Belief:
        """What the controller believes of the model now."""
        return self.state.belief

    @property
    def decisions(self) -> list[DecisionRecord]:
        """The record of every decision kept (:attr:`lcw.rhc.RHCLog.decisions`)."""
        return self.log.decisions

    @property
    def step_time(self) -> float:
        """The present step's duration (s): the model's, or a supervisor's change of it."""
        s = self.state
        return self.model.step_time if s.step_time is None else s.step_time

    @property
    def reference(self) -> Reference | None:
        """The leg reference in force."""
        return None if self.state.plan is None else self.state.plan.reference

    # ------------------------------------------------------------------ gaits and durations
    def retarget(self, gait: Gait, step_time: float | None = None) -> None:
        """Walk ``gait`` from the next step on: call between steps, before :meth:`start_step`; the coming step
        lasts ``step_time`` (s; None: the gait's t_f, see :meth:`retime`).

        The model becomes ``gait``'s (:meth:`lcw.rhc.RHCModel.retarget`: its S1^f and S2^f, step time,
        schedule, QPs and linearization) and the orbit aimed at its designed one; the plan in force, the
        belief and the log carry over. Moving from orbit to orbit this way is one step of eq. (20) with new
        targets: the same constraints hold as on an orbit. The next step is a transition step
        (:attr:`lcw.rhc.RHCState.transition`) for the torque-change term (:class:`lcw.rhc.TorqueChange`).
        With :class:`lcw.rhc.BeliefOrbit` the next decision moves the new gait's orbit to the believed model.
        """
        self.model, self.state = self._retargeted(gait, step_time)

    def _retargeted(self, gait: Gait, step_time: float | None) -> tuple[RHCModel, RHCState]:
        model = self.model.retarget(gait)
        if step_time is not None:
            model = model.retimed(step_time)
        return model, dataclasses.replace(self.state, orbit=model.designed, retargeted=True)

    def retime(self, step_time: float) -> None:
        """The coming step ends at the orbit aimed at after ``step_time`` (s) instead of its t_f: call between
        steps, before :meth:`start_step`. The step's end S2^f and target S1^f stay the orbit's, so a step
        that lands arrives on the orbit's post-impact state whatever its duration; only the decision schedule
        and the QP's samples follow the duration (a 2-step horizon's second step keeps the orbit's t_f). A
        transition step may take longer than the new orbit's step: the hips then have more time to move the
        torso. ``retime(gait.step_time)`` restores the orbit's own timing; unlike :meth:`retarget` it does
        not make the step a transition step."""
        self.model = self.model.retimed(step_time)

    def preview(
        self, gait: Gait, t: float, q: np.ndarray, dq: np.ndarray, step_time: float | None = None
    ) -> DecisionRecord:
        """The first decision a step starting at t from the post-impact state (q, dq) would make aiming at
        ``gait`` with a duration of ``step_time`` (s; None: the gait's; :meth:`retarget`), without changing
        this controller (its record: predicted torso error, failure, peak torque)."""
        model, state = self._retargeted(gait, step_time)
        record = self._start(model, state, t, q, dq, ()).record
        assert record is not None  # a step's first decision has its whole duration ahead
        return record

    # ------------------------------------------------------------------ the controller protocol
    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Impact (or start): new step, decision i = 0, reviewed by the supervisors."""
        self.commit(self.review(self._start(self.model, self.state, t, q, dq, self.on_decision)))

    def touchdown(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """The swing foot touched down at t with the state (q, dq) (old labels), and the impact lasts: an
        engine whose impacts are not instantaneous calls this, then :meth:`start_step` at the impact's end
        (the impact estimate learns from it, :class:`lcw.rhc.ImpactEstimator`)."""
        self.state = dataclasses.replace(self.state, touchdown=(float(t), float(np.asarray(q, float)[1])))

    def _start(
        self,
        model: RHCModel,
        state: RHCState,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        hooks: list[Hook] | tuple,
    ) -> Outcome:
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        state, request = self.request(state, t, q, dq, first=True)
        return decide(model, state.next_step(t), request, hooks)

    def next_update(self, t: float) -> float | None:
        """The next decision instant tau_k^i > t, or a supervisor's next check instant."""
        s = self.state
        return self.model.schedule(s.step_time).next_update(t, s.t_k, s.i)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """A decision instant tau_k^i (the decision, reviewed by the supervisors), or a check instant (each
        supervisor in turn may decide now)."""
        s = self.state
        if s.rescue is not None:
            return  # a supervisor's law holds the rest of the step
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        i = self.model.schedule(s.step_time).decision_index(t, s.t_k)
        if i is not None and i > s.i:  # (a lengthened step's instants can fall on one already decided)
            state, request = self.request(dataclasses.replace(s, i=i), t, q, dq)
            self.commit(self.review(self.decide(state, request)))
            return
        for part in self.settings.supervisors:
            outcome = part.between(self, t=t, q=q, dq=dq)
            if outcome is not None:
                self.commit(outcome)
                return

    def checks(self, t: float) -> CheckInstants | None:
        """The check instants after t up to the next decision instant (:class:`lcw.sim.CheckInstants`), each
        with the legs' tracking error above which :meth:`update` may decide there: the smallest threshold
        of the supervisors' watches (:meth:`lcw.rhc.supervisors.Supervisor.watch`) whose ``min_remaining``
        holds there, inf where none does and all through a rescued step; None before the first decision or
        when a supervisor does not say what it watches."""
        s, settings = self.state, self.settings
        if self._watches[0] is not settings:
            self._watches = (settings, [part.watch() for part in settings.supervisors])
        watches = [w for w in self._watches[1] if w is not None]
        if s.law is None or len(watches) < len(self._watches[1]):
            return None
        instants, until = self.model.schedule(s.step_time).checks(t, s.t_k, s.i)
        times = np.array(instants)
        remaining = (s.t_k + self.step_time) - times  # as lcw.rhc.EventTrigger.early has it
        watched = [] if s.rescue is not None else [(w.threshold, w.min_remaining) for w in watches]
        limits = check_limits(times, remaining, watched)
        ref = s.law.reference
        reference = (ref.coefficients, ref.t0, ref.eta, s.law.settings.end_fade)
        return CheckInstants(times, limits, reference, until)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Tracking torque of the plan in force (N m), or the rescue's: the torque of :meth:`law`."""
        law = self.law(t)
        if law is None:
            raise ControllerError("torque() called before start_step()")
        return law.torque(t, q, dq)

    def law(self, t: float) -> TrackingLaw | PathLaw | None:
        """The law :meth:`torque` follows from t until the next decision (the reference in force tracked by
        computed torque, with both its Python and its compiled form; or a supervisor's law to the end of the
        step, :class:`lcw.planning.virtual.PathLaw`, also in both forms), None before the first decision."""
        s = self.state
        return s.law if s.rescue is None else s.rescue

    # ------------------------------------------------------------ the decision (lcw.rhc.supervisors.Planner)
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
        """The decision at t for the measured (q, dq) from ``state`` (``first``: the first of the step about
        to start; ``early``: between decision instants): ``state`` with the belief the state estimate
        updated, and the request planning from the estimate, stopping where the supervisors say
        (:meth:`lcw.rhc.supervisors.Supervisor.stop_error`)."""
        s = self.settings
        qp, dqp, belief = s.state.estimate(
            t=t,
            q=q,
            dq=dq,
            impact=first,
            plan=state.plan,
            step=state.step,
            law=state.law,
            belief=state.belief,
            context=self.model.context,
        )
        offset = (0.0, 0.0)
        if not first:
            offset = (float(np.max(np.abs(q[:2] - qp[:2]))), float(np.max(np.abs(dq[:2] - dqp[:2]))))
        planned = None if first or early else state.planned_error
        stops = [
            x for part in s.supervisors if (x := part.stop_error(first=first, planned=planned)) is not None
        ]
        tolerance = max(s.solver.tolerance, *stops) if stops else None
        seen = self.model.touchdown(state.touchdown, t, q, dq) if first else None
        request = Request(t, qp, dqp, first, (q, dq), offset, tolerance=tolerance, touchdown=seen)
        return dataclasses.replace(state, belief=belief), request

    def planning_state(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """The state a decision at t plans from, for the measured (q, dq) (for ``impact``: the post-impact
        state of a step starting at t), by the state estimate of the settings, which updates the belief."""
        self.state, request = self.request(
            self.state, t, np.asarray(q, float), np.asarray(dq, float), first=impact
        )
        return request.q, request.dq

    def decide(self, state: RHCState, request: Request) -> Outcome:
        """The decision of ``request`` from ``state`` on the controller's model, seen by the hooks unless it
        is a preview (:func:`lcw.rhc.decision.decide`)."""
        return decide(self.model, state, request, () if request.preview else self.on_decision)

    def review(self, outcome: Outcome) -> Outcome:
        """A decision after every supervisor's review, in the order of the settings (each supervisor says
        which decisions it acts on: the first of a step, the later ones, or both)."""
        if outcome.record is None:
            return outcome
        for part in self.settings.supervisors:
            outcome = part.review(self, outcome)
        return outcome

    def commit(self, outcome: Outcome) -> None:
        """Keep ``outcome``'s state; log its record if kept, and the start of a supervisor's law (at a
        decision: a rescue; without one: an overdue step)."""
        if outcome.state.rescue is not None and outcome.before.rescue is None:
            (self.log.rescues if outcome.record is not None else self.log.overdue).append(outcome.request.t)
        self.state = outcome.state
        if outcome.record is not None and outcome.kept:
            self.log.decisions.append(outcome.record)
