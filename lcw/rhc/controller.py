"""The receding-horizon controller of section 5 (eqs. 11-20), an :class:`lcw.sim.LawController`.

The simulator calls :meth:`RHCController.start_step` after each impact (decision i = 0) and
:meth:`RHCController.update` at each later instant :meth:`RHCController.next_update` returns
(:mod:`lcw.rhc.trigger`). At each decision, with the remaining time ``eta = t_k + t_f - tau`` (eq. 13):

1. estimate the state to plan from (:mod:`lcw.rhc.estimation.state`);
2. update the belief about the model: the torso mass, then the disturbance delta
   (:mod:`lcw.rhc.estimation`);
3. build the decision problem (:class:`lcw.rhc.problem.DecisionProblem`): the family of eq. (14) from the
   present S2 and the present reference acceleration (the one applied just before, so that the commanded
   acceleration, hence the torque, is continuous; at i = 0 the acceleration is free), the torso state, the
   belief, and the terms of the settings;
4. solve it: from the plan in force expressed in the new family (:mod:`lcw.rhc.guesses`), Gauss-Newton on
   eq. (20) with one ProxSuite QP per iteration (:mod:`lcw.rhc.solver`)::

       min  sum_m w_m ||psi+_m - S1^f||_Q^2  +  rho / (n_s u_max^2) sum_j |du_j/dP P|^2  +  ||P||_R^2
       s.t. trust region and bounds on P; at the n_s samples of the planned step(s), linearized:
            |u| <= u_max - margin,  F_n >= F_min,  |F_t| <= (mu - margin) F_n,
            no early impact (on the final approach q1 + q2 <= -clearance), dq1 + dq2 >= rate at impact

5. keep the plan: the last iterate if its nonlinear prediction is physical, else the most accurate physical
   iterate, else the previous plan (each counted as a failure in :class:`lcw.rhc.DecisionRecord`).

Between decisions the legs track the plan's reference (:class:`lcw.planning.TrackingLaw`, handed to the
simulator by :meth:`RHCController.law`). With a :class:`lcw.rhc.PathRescue`, a mid-step decision that finds no
plan saving the step hands the rest of it to the orbit's virtual constraints
(:class:`lcw.planning.virtual.PathLaw`); the next step starts afresh, as from a start without a plan.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable

import numpy as np

from lcw.errors import ControllerError
from lcw.gait import Gait
from lcw.model.point_mass import point_mass_model
from lcw.model.walker import Walker
from lcw.planning.horizon import HorizonPredictor
from lcw.planning.prediction import make_predictor
from lcw.planning.reference import Reference
from lcw.planning.tracking import Tracker, TrackingLaw
from lcw.planning.virtual import OrbitPath, PathLaw
from lcw.rhc.estimation import EstimationContext
from lcw.rhc.guesses import OrbitLinearization, StartingPoint, warm_start
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.qp import LeastSquaresQP
from lcw.rhc.records import Belief, DecisionRecord, Plan
from lcw.rhc.retarget import OrbitTarget
from lcw.rhc.settings import OneStepHorizon, RHCSettings, TwoStepHorizon
from lcw.rhc.solver import Candidate, Iterates, choose_plan, gauss_newton
from lcw.rhc.terms import LookAheadTerm, ParameterBox, Target, TorqueChangeTerm
from lcw.rhc.trigger import DecisionSchedule

MAX_STEP_TIME = 3.0
"""The longest a present step may last (s): :meth:`RHCController.retime`, and a step's change by a
:class:`lcw.rhc.StepExtension` (a longer preview beyond it is not made)."""


class RHCController:
    """Receding-horizon controller (section 5) for a designed gait (module doc).

    Attributes:
        settings: the :class:`RHCSettings`.
        belief: what the controller believes of the model now (:class:`lcw.rhc.Belief`).
        plan: the plan in force (:class:`lcw.rhc.Plan`), None before the first decision.
        decisions: the :class:`DecisionRecord` of every decision so far.
        triggered: times (s) of the event-triggered extra decisions.
        rescues: times (s) of the decisions that handed their step to the rescue (:class:`lcw.rhc.PathRescue`).
        checks: the :class:`DecisionRecord` of every decision of the rescue's check (:attr:`PathRescue.check`),
            kept or forgotten (a kept one is in ``decisions`` too).
        qp: the one :class:`lcw.rhc.qp.LeastSquaresQP` (ProxSuite object) reused by all decisions.
        on_decision: callables ``(problem, start P)`` called at the start of each decision's Gauss-Newton
            (for instrumentation, e.g. re-solving the same problems with another solver).
        transition: the present step aims at a new orbit (:meth:`retarget` was called before it).
    """

    def __init__(self, walker: Walker, gait: Gait, settings: RHCSettings | None = None) -> None:
        s = self.settings = settings or RHCSettings()
        self.walker, self.gait = walker, gait
        self.family = s.family()
        predictor = make_predictor(walker, s.prediction)
        self.horizon = HorizonPredictor(
            predictor, self.family, s.horizon.steps, gait.z2_final, gait.dz2_final, gait.step_time
        )
        self.tracker = Tracker(walker, s.tracking, s.limits)
        self._law_model = point_mass_model(walker)[0]
        self.schedule = DecisionSchedule(gait.step_time, s.decisions, s.checks())
        self.target = np.asarray(gait.torso_post, dtype=float)
        w = np.asarray(s.weights, dtype=float)
        self.context = EstimationContext(w, predictor, self.tracker, s.tracking, float(walker.params.MT))
        for estimator in (s.torso_mass, s.model):
            if estimator is not None:
                estimator.check(predictor)
        self.estimators = tuple(e for e in (s.torso_mass, s.model, s.disturbance) if e is not None)
        self.orbit = OrbitTarget(
            gait,
            s.retarget,
            float(walker.params.MT),
            None if s.model is None else lambda slope, mass: s.model.predictor_for(self.context, slope, mass),
        )
        intermediate = s.horizon.intermediate_weight if isinstance(s.horizon, TwoStepHorizon) else 0.0
        self._target = Target(self.target, w, intermediate)
        self._box, self._regularization = self._parameter_box()
        self._constraints = () if s.constraints is None else s.constraints.terms()
        self.qp, self.soft_qp = self._sized_qps(gait.step_time)
        self.transition = False
        self.linearization = OrbitLinearization(gait, self.family, predictor)
        shifted = s.disturbance is not None and s.disturbance.shifted_start
        self.starting_point = StartingPoint(
            self.linearization, s.first_guess, shifted, self._orbit_guess, self.orbit
        )
        self._error_terms = self._look_ahead()
        initial = 0.0 if s.disturbance is None else s.disturbance.initial
        self.belief = Belief(initial, float(walker.params.MT), predictor)
        self.plan: Plan | None = None
        self._law: TrackingLaw | None = None
        self.decisions: list[DecisionRecord] = []
        self.triggered: list[float] = []
        self.rescues: list[float] = []
        self.checks: list[DecisionRecord] = []
        self._rescue: PathLaw | None = None  # the rescue's law while it holds the present step
        self._path: OrbitPath | None = None  # the orbit's path, fitted on the first rescue
        self.on_decision: list[Callable[[DecisionProblem, np.ndarray], None]] = []
        self._step, self._t_k, self._i = -1, 0.0, 0
        self._retargeted = False  # retarget() was called: the coming step aims at a new orbit
        self._extended: tuple[float, float] | None = None  # (planned, extended) duration of the step (s)

    def _look_ahead(self) -> tuple[LookAheadTerm, ...]:
        """The look-ahead term on the orbit aimed at, if the horizon has one (and, on a transition step, a
        weight there)."""
        s, o = self.settings, self.orbit
        look = s.horizon.look_ahead if isinstance(s.horizon, OneStepHorizon) else None
        if look is None:
            return ()
        weight = look.at(self.transition)
        if weight == 0.0:
            return ()
        return (
            LookAheadTerm(weight, self.context.weights, self.linearization, o.q_plus, o.dq_plus, o.target),
        )

    def _sized_qps(self, step_time: float) -> tuple[LeastSquaresQP, LeastSquaresQP | None]:
        """The QP sized for a present step of ``step_time`` (s) and the horizon's steps of the orbit's, and the
        same with soft rows for the steps from unphysical plans (:attr:`lcw.rhc.PlanConstraints.violated`;
        None without)."""
        h, s = self.horizon, self.settings
        samples = h.samples_per_horizon() + max(
            0, h.predictor.max_samples(step_time) - h.predictor.max_samples(h.step_time)
        )
        rows = h.dimension + sum(term.row_count(samples) for term in self._constraints)
        soft = None if s.constraints is None else s.constraints.violated
        qp = LeastSquaresQP(h.dimension, rows, eps_abs=s.solver.qp_eps_abs)
        return qp, None if soft is None else LeastSquaresQP(
            h.dimension, rows, eps_abs=s.solver.qp_eps_abs, soft=soft
        )

    def _parameter_box(self) -> tuple[ParameterBox, np.ndarray]:
        """The trust region, bounds and regularization of each entry of P (bumps by leg, end parameters)."""
        s, h = self.settings, self.horizon
        trust, bound, reg = [], [], []
        for fam in [self.family] + ([h.next_family] if h.next_family is not None else []):
            for j in fam.bump_joints:
                trust += [s.bumps.trust[j]] * 2
                bound += [s.bumps.bound[j]] * 2
                reg += [s.solver.regularization] * 2
            if fam.end_parameters:
                trust += [s.step_end.trust] * 3
                bound += [s.step_end.bound] * 3
                reg += [s.step_end.weight] * 3
        end = slice(self.family.dimension - 3, self.family.dimension) if self.family.end_parameters else None
        return ParameterBox(np.array(trust), np.array(bound), end), np.array(reg)

    def _orbit_guess(self, J_p: np.ndarray, du: np.ndarray, error: np.ndarray) -> np.ndarray:
        """P (the first step's parameters, the rest 0) of ``min ||J_p p + error||_Q^2 + rho ||du p||^2 /
        (K u_max^2) + ||p||_R^2`` within the bounds: the first guesses on the designed orbit's linearization
        (J_p: torso-error Jacobian in p; du: torque sensitivities at the K samples; error: the linearized
        torso error at p = 0, rad and rad/s)."""
        s = self.settings
        n = J_p.shape[1]
        sw = np.sqrt(self.context.weights)
        c = np.sqrt(s.torque_change.at(True, self.transition) / (du.shape[0] * s.limits.u_max**2))
        reg = self._regularization[:n]
        A = np.vstack([sw[:, None] * J_p, c * du.reshape(-1, n), np.diag(np.sqrt(reg + 1e-12))])
        b = np.concatenate([-sw * error, np.zeros(A.shape[0] - 2)])
        P = np.zeros(self.horizon.dimension)
        P[:n] = np.clip(np.linalg.lstsq(A, b, rcond=None)[0], -self._box.bound[:n], self._box.bound[:n])
        return P

    GAIT_PARTS = (
        "gait",
        "horizon",
        "schedule",
        "target",
        "_target",
        "orbit",
        "qp",
        "soft_qp",
        "linearization",
        "starting_point",
        "_error_terms",
        "_path",
    )
    """What :meth:`retarget` replaces: every part built from the gait."""

    def retarget(self, gait: Gait, step_time: float | None = None) -> None:
        """Walk ``gait`` from the next step on: call between steps, before :meth:`start_step`; the coming step
        lasts ``step_time`` (s; None: the gait's t_f, see :meth:`retime`).

        The parts built from the gait (:attr:`GAIT_PARTS`: the target S1^f and the orbit aimed at, the
        horizon's S2^f and step time, the decision schedule, the QP sized for that step time, the orbit
        linearization of the first guesses and of the look-ahead) become those of a controller built on
        ``gait``; the plan in force, the belief and the records carry over. Moving from orbit to orbit this way
        is one step of eq. (20) with new targets: the same constraints hold as on an orbit. The next step is
        a transition step (:attr:`transition`) for the torque-change term (:class:`lcw.rhc.TorqueChange`). With
        :class:`lcw.rhc.BeliefOrbit` the next decision moves the new gait's orbit to the believed model.
        """
        fresh = RHCController(self.walker, gait, self.settings)
        for name in self.GAIT_PARTS:
            setattr(self, name, getattr(fresh, name))
        self.starting_point.orbit_guess = self._orbit_guess
        self._retargeted = True
        if step_time is not None:
            self.retime(step_time)

    def retime(self, step_time: float) -> None:
        """The coming step ends at the orbit aimed at after ``step_time`` (s) instead of its t_f: call between
        steps, before :meth:`start_step`. The step's end S2^f and target S1^f stay the orbit's, so a step
        that lands arrives on the orbit's post-impact state whatever its duration; only the decision schedule
        and the QP's samples follow the duration (a 2-step horizon's second step keeps the orbit's t_f). A
        transition step may take longer than the new orbit's step: the hips then have more time to move the
        torso (docs/gait_family.md). ``retime(gait.step_time)`` restores the orbit's own timing; unlike
        :meth:`retarget` it does not make the step a transition step. (A :class:`lcw.rhc.StepExtension` lengthens
        or shortens the present step mid-step the same way.)
        """
        ok = isinstance(step_time, (int, float)) and not isinstance(step_time, bool)
        if not (ok and math.isfinite(step_time) and 0.0 < step_time <= MAX_STEP_TIME):
            raise ControllerError(
                f"the step time of a step must be in (0, {MAX_STEP_TIME:g}] s, got {step_time!r} s"
            )
        self._time(float(step_time))

    def _time(self, step_time: float) -> None:
        """The decision schedule and the QPs of a present step of ``step_time`` (s)."""
        self.schedule = DecisionSchedule(step_time, self.settings.decisions, self.settings.checks())
        self.qp, self.soft_qp = self._sized_qps(step_time)

    def preview(
        self, gait: Gait, t: float, q: np.ndarray, dq: np.ndarray, step_time: float | None = None
    ) -> DecisionRecord:
        """The first decision a step starting at t from the post-impact state (q, dq) would make aiming at
        ``gait`` with a duration of ``step_time`` (s; None: the gait's; :meth:`retarget`), without changing
        this controller (its record: predicted torso error, failure, peak torque)."""
        trial = copy.copy(self)
        trial.decisions, trial.triggered, trial.on_decision = [], [], []
        trial.retarget(gait, step_time)
        trial.start_step(t, q, dq)
        return trial.decisions[-1]

    # ------------------------------------------------------------------ the controller protocol
    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Impact (or start): new step, decision i = 0."""
        q, dq = self.planning_state(t, np.asarray(q, float), np.asarray(dq, float), impact=True)
        if self._extended is not None and self.schedule.t_f == self._extended[1]:
            self._time(self._extended[0])  # the next step walks the planned duration again
        self._extended = None
        self._rescue = None
        self._step += 1
        self._t_k, self._i = t, 0
        self.transition, self._retargeted = self._retargeted, False
        self._error_terms = self._look_ahead()  # its weight on a transition step
        self._decide(t, q, dq, first=True)

    def next_update(self, t: float) -> float | None:
        """Next decision instant tau_k^i > t, or the trigger's next check (:mod:`lcw.rhc.trigger`)."""
        return self.schedule.next_update(t, self._t_k, self._i)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Decision instant tau_k^i, or an event-trigger check instant."""
        if self._rescue is not None:
            return  # the rescue holds the rest of the step
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        n = len(self.decisions)
        i = self.schedule.decision_index(t, self._t_k)
        trigger, rescue = self.settings.trigger, self.settings.rescue
        if i is not None and i > self._i:  # (a lengthened step's instants can fall on one already decided)
            self._i = i
            self._scheduled_decision(t, q, dq)
        else:
            eta = self._t_k + self.schedule.t_f - t
            if trigger is not None and trigger.fires(t, eta, q, dq, self._law):
                self.triggered.append(t)
                self._decide(t, q, dq, first=False)
            elif (
                rescue is not None
                and rescue.check is not None
                and rescue.check.fires(t, eta, q, dq, self._law)
            ):
                self._check(t, q, dq)
                return
        decided = len(self.decisions) > n
        if (
            rescue is not None
            and decided
            and rescue.engages(self.decisions[-1], lambda: self._surplus(q, dq))
        ):
            self._start_rescue(t)

    def _surplus(self, q: np.ndarray, dq: np.ndarray) -> float:
        """The walker's energy at (q, dq) above the orbit's at the same stance angle (J)."""
        return self.walker.energy(q, dq) - float(self._orbit_path().energy(float(q[0])))

    def _orbit_path(self) -> OrbitPath:
        """The designed orbit's path (:class:`lcw.planning.virtual.OrbitPath`), fitted on first use."""
        if self._path is None:
            q, dq = self.linearization.path_samples()
            energy = np.array([self.walker.energy(a, b) for a, b in zip(q, dq, strict=True)])
            self._path = OrbitPath.fit(q, energy, self.settings.rescue.degree)
        return self._path

    def _check(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """The rescue's check at t (:attr:`lcw.rhc.PathRescue.check` fired): the scheduled decision, made now;
        it rescues if it engages the rescue, replaces the plan in force if that plan falls from the present
        state and it found a physical one, and is forgotten otherwise."""
        trial = copy.copy(self)
        trial.decisions, trial.triggered, trial.on_decision = [], [], []
        trial._scheduled_decision(t, q, dq)
        if not trial.decisions:
            return
        record = trial.decisions[-1]
        self.checks.append(record)
        if self.settings.rescue.engages(record, lambda: self._surplus(q, dq)):
            self._start_rescue(t)
        elif not math.isfinite(record.initial_error) and not record.failed:
            kept = {name: getattr(self, name) for name in ("decisions", "triggered", "on_decision")}
            vars(self).update(vars(trial))
            vars(self).update(kept)
            self.decisions.append(record)
            self.triggered.append(t)

    def _scheduled_decision(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """The decision of a decision instant at t from the measured (q, dq): from the planning state, with the
        step extension's previews."""
        qp, dqp = self.planning_state(t, q, dq, impact=False)
        offset = (float(np.max(np.abs(q[:2] - qp[:2]))), float(np.max(np.abs(dq[:2] - dqp[:2]))))
        before = copy.copy(self) if self.settings.extension is not None and self._extended is None else None
        self._decide(t, qp, dqp, first=False, legs_offset=offset)
        if before is not None:
            self._extend(before, t, qp, dqp, offset)

    def _start_rescue(self, t: float) -> None:
        """Hand the rest of the present step to the rescue's law (:class:`lcw.rhc.PathRescue`)."""
        self._rescue = self.settings.rescue.law(self.walker, self._orbit_path(), self.settings.limits.u_max)
        self.plan = None  # no plan predicts this step: the next one starts as a run does
        self.rescues.append(t)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Tracking torque of the plan in force (N m), or the rescue's: the torque of :meth:`law` (a variant
        with another torque provides another law, which both integrators then follow)."""
        law = self.law(t)
        if law is None:
            raise ControllerError("torque() called before start_step()")
        return law.torque(t, q, dq)

    def law(self, t: float) -> TrackingLaw | PathLaw | None:
        """The law :meth:`torque` follows from t until the next decision (the reference in force tracked by
        computed torque, with both its Python and its compiled form; or the rescue's law, which has no compiled
        form, to the end of the step), None before the first decision."""
        return self._law if self._rescue is None else self._rescue

    @property
    def reference(self) -> Reference | None:
        """The leg reference in force."""
        return None if self.plan is None else self.plan.reference

    def step_statistics(self, step: int) -> tuple[int, int]:
        """(QP solves, failed decisions) during step ``step``."""
        ds = [d for d in self.decisions if d.step == step]
        return sum(d.iterations for d in ds), sum(1 for d in ds if d.failed)

    def aimed_at(self, step: int) -> np.ndarray | None:
        """The target S1^f the last decision of step ``step`` aimed at (rad, rad/s): the designed orbit's, or
        the believed plant's with :class:`lcw.rhc.BeliefOrbit`; None if the step had no decision."""
        last = next((d for d in reversed(self.decisions) if d.step == step), None)
        return None if last is None else last.target.copy()

    def decision_times(self) -> list[float]:
        """Wall-clock time of every decision so far (s)."""
        return [d.wall_time for d in self.decisions]

    # ------------------------------------------------------------------ the decision
    def planning_state(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool = False
    ) -> tuple[np.ndarray, np.ndarray]:
        """The state a decision at t plans from, for the measured (q, dq) (for ``impact``: the post-impact
        state of a step starting at t), by the state estimator of the settings, which updates the belief."""
        q, dq, self.belief = self.settings.state.estimate(
            t, q, dq, impact, self.plan, self._step, self._law, self.belief, self.context
        )
        return q, dq

    def base_reference(self, t: float, q: np.ndarray, dq: np.ndarray, first: bool) -> Reference:
        """The p = 0 member of the present step's family at t from the planning state (q, dq): to S2^f from
        the present leg state and, at a mid-step decision, the present reference acceleration."""
        g = self.gait
        eta = self._t_k + self.schedule.t_f - t
        a0 = None if first or self.plan is None else self.plan.reference.evaluate(t)[2]
        return self.family.build(t, eta, q[:2], dq[:2], a0, g.z2_final, g.dz2_final)

    def problem(
        self, base: Reference, q: np.ndarray, dq: np.ndarray, first: bool, anchor: np.ndarray | None = None
    ) -> DecisionProblem:
        """The decision problem at ``base.t0`` for the planning state (q, dq) with the present belief; ``anchor``:
        the P the torque-change term measures the change from (None: p = 0; :class:`lcw.rhc.TorqueChange`)."""
        s = self.settings
        effort = (TorqueChangeTerm(s.torque_change.at(first, self.transition), s.limits.u_max, anchor),)
        return DecisionProblem(
            base=base,
            torso=np.array([q[2], dq[2]]),
            first=first,
            disturbance=self.belief.disturbance,
            horizon=self.horizon.with_predictor(self.belief.predictor),
            target=self._target,
            error_terms=self._error_terms,
            effort_terms=effort,
            regularization=self._regularization,
            box=self._box,
            constraints=self._constraints,
            limits=s.limits,
            params=self.walker.params,
            slope_forces=s.disturbance is not None and s.disturbance.slope_forces,
        )

    def _solve(self, problem: DecisionProblem, start: Candidate, steps: int) -> Iterates:
        sv = self.settings.solver
        last = self.decisions[-1] if self.decisions else None
        planned = last.predicted_error if last is not None and last.step == self._step else None
        stop = sv.stop_error(problem.first, planned)
        return gauss_newton(
            problem, self.qp, *start, steps, sv.max_iterations(problem.first), stop, self.soft_qp
        )

    def _decide(
        self,
        t: float,
        q: np.ndarray,
        dq: np.ndarray,
        first: bool,
        legs_offset: tuple[float, float] = (0.0, 0.0),
        warm: bool = True,
    ) -> None:
        """The decision at t from the planning state (q, dq), Gauss-Newton from the plan in force (``warm``) or
        from p = 0."""
        wall0 = time.perf_counter()
        eta = self._t_k + self.schedule.t_f - t
        if eta <= 1e-9:
            return  # past the planned impact: keep extrapolating the plan in force
        base = self.base_reference(t, q, dq, first)
        previous = None if first or self.plan is None else (self.plan.P, self.plan.prediction)
        P = (
            warm_start(self.horizon, self.family, self.plan, base, first)
            if warm
            else np.zeros(self.horizon.dimension)
        )
        torso = np.array([q[2], dq[2]])
        for estimator in self.estimators:
            self.belief = estimator.update(self.belief, self.plan, self._step, t, torso, first, self.context)
        if first and self.orbit.follow(self.belief):  # the orbit aimed at changes between steps
            self.target = self.orbit.target
            self._target = Target(self.target, self._target.weights, self._target.intermediate_weight)
            self._error_terms = self._look_ahead()
        anchor = P.copy() if self.transition and not first else None  # keep the transition the step planned
        problem = self.problem(base, q, dq, first, anchor)
        cur = problem.predict(P)
        err0 = problem.error(cur)
        for hook in self.on_decision:
            hook(problem, P)
        anchor = self._predicted_torso(t) if cur.fell and not first else None
        P, cur, iterations = self.starting_point.start(problem, P, cur, q, dq, self._solve, anchor)
        result = self._solve(problem, (P, cur), problem.horizon.steps)
        (P, plan), status, failed = choose_plan(problem, result, previous)
        self.plan = Plan(self._step, t, torso.copy(), P, plan, self.belief, legs_offset)
        tracker = None if self._adapted_tracking() else self.tracker
        model = self.belief.predictor.model if tracker is None else self._law_model
        self._law = TrackingLaw(
            plan.references[0], self.settings.tracking, self.settings.limits, tracker, model
        )
        peak = float(np.max(np.abs(plan.sample_u))) if plan.sample_u.size else math.nan
        self.decisions.append(
            DecisionRecord(
                step=self._step,
                index=self._i,
                t=t,
                eta=eta,
                iterations=iterations + result.iterations,
                failed=failed,
                status=status,
                predicted_error=problem.error(plan),
                initial_error=err0,
                next_impact_error=problem.error(plan, 0),
                p=P.copy(),
                peak_torque=peak,
                wall_time=time.perf_counter() - wall0,
                disturbance=problem.disturbance,
                torso_mass=self.belief.torso_mass,
                slope=self.belief.slope,
                target=self.target.copy(),
            )
        )

    def _extend(
        self, before: RHCController, t: float, q: np.ndarray, dq: np.ndarray, offset: tuple[float, float]
    ) -> None:
        """The decision at t, made from the controller ``before`` it, again with the step shortened or
        extended (:class:`lcw.rhc.StepExtension`) if its plan misses the orbit; the best preview replaces it
        (a shorter step only if it beats the plan's own predicted error). The decision's record counts the QPs
        and the wall time of every preview."""
        ext, record = self.settings.extension, self.decisions[-1]
        if not (record.failed or record.predicted_error > ext.threshold):
            return
        wall0 = time.perf_counter()
        planned, solves = self.schedule.t_f, record.iterations
        best, best_error = None, math.inf if record.failed else record.predicted_error
        for change in ext.changes(self._t_k + planned - t):
            if planned + change > MAX_STEP_TIME:
                continue
            trial = copy.copy(before)
            trial.decisions, trial.triggered, trial.on_decision = [], [], []
            trial._time(planned + change)
            trial._decide(t, q, dq, first=False, legs_offset=offset, warm=False)
            if not trial.decisions:
                continue  # a shorter step whose planned impact has passed
            r = trial.decisions[-1]
            solves += r.iterations
            bar = (
                min(best_error, record.predicted_error) if change < 0 else best_error
            )  # shorter: beat the plan
            if not r.failed and r.predicted_error < bar:
                best, best_error = trial, r.predicted_error
                if best_error <= ext.tolerance:
                    break
        wall = record.wall_time + time.perf_counter() - wall0
        if best is None:
            record.iterations, record.wall_time = solves, wall
            return
        for name in (
            "plan",
            "_law",
            "belief",
            "target",
            "_target",
            "_error_terms",
            "schedule",
            "qp",
            "soft_qp",
        ):
            setattr(self, name, getattr(best, name))
        self.decisions[-1] = best.decisions[-1]
        self.decisions[-1].iterations, self.decisions[-1].wall_time = solves, wall
        self._extended = (planned, best.schedule.t_f)

    def _predicted_torso(self, t: float) -> np.ndarray | None:
        """The torso state (q3, dq3) the plan in force predicted for t (None: none, or it fell)."""
        plan = self.plan
        if plan is None or plan.step != self._step:
            return None
        out = plan.belief.predictor.torso_at(plan.reference, plan.torso, plan.t, t, plan.belief.disturbance)
        return None if out is None else out[0]

    def _adapted_tracking(self) -> bool:
        """The tracking's computed torque runs on the believed model (the estimate's point masses)."""
        s = self.settings
        return s.model is not None or (s.torso_mass is not None and s.torso_mass.adapt_tracking)
