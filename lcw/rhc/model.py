"""What the gait and the settings fix for the RHC: its model (:class:`RHCModel`).

Built once per controller and gait (and step duration), never changed by a decision: the reference family
and the horizon's prediction, the designed orbit and its linearization, the parameter box, the tracking,
the decision schedule and the QPs sized for a step. :meth:`RHCModel.retarget` gives the model of another
gait (a speed command's next orbit), :meth:`RHCModel.retimed` that of another step duration. What changes
while walking is the state (:class:`lcw.rhc.RHCState`), and a decision (:func:`lcw.rhc.decision.decide`)
maps the model, a state and a measurement to the next state.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lcw.errors import ControllerError
from lcw.gait import Gait
from lcw.model.point_mass import PointMassModel, point_mass_model
from lcw.model.walker import Walker
from lcw.planning.horizon import HorizonPredictor
from lcw.planning.prediction import CompiledPredictor, TorsoPredictor, make_predictor
from lcw.planning.reference import Reference, ReferenceFamily
from lcw.planning.tracking import Tracker, TrackingLaw
from lcw.planning.virtual import OrbitPath
from lcw.rhc.constraints import ParameterBox
from lcw.rhc.estimation import EstimationContext, believed_predictor, capability, impact_target
from lcw.rhc.guesses import StartingPoint
from lcw.rhc.linearization import OrbitLinearization
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.qp import LeastSquaresQP
from lcw.rhc.records import Belief, Touchdown
from lcw.rhc.schedule import MAX_STEP_TIME, DecisionSchedule
from lcw.rhc.settings import RHCSettings, TwoStepHorizon
from lcw.rhc.state import RHCState
from lcw.rhc.target import AimedOrbit
from lcw.rhc.terms import ObjectiveTerm, Sensitivities, Target, TermContext


@dataclass(frozen=True)
class Shared:
    """The parts of a model that every gait of one controller shares (its walker and settings fix them), and
    the caches of what the models compute once: the QPs by size and the models of other gaits."""

    predictor: TorsoPredictor
    tracker: Tracker
    law_model: PointMassModel | None
    context: EstimationContext
    family: ReferenceFamily
    box: ParameterBox
    regularization: np.ndarray
    qps: dict[tuple[int, bool], LeastSquaresQP] = field(default_factory=dict)
    gaits: dict[int, tuple[Gait, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class RHCModel:
    """The RHC's model (module doc).

    Attributes:
        walker: the controller's model walker; gait: the gait it walks; settings: its settings.
        step_time: the planned duration of a step (s): the gait's t_f, or a speed command's
            (:meth:`retimed`).
        horizon: the prediction over the horizon; linearization: the designed orbit's.
        designed: the designed orbit (:class:`lcw.rhc.target.AimedOrbit`).
        shared: what the models of other gaits share with this one (:class:`Shared`).
    """

    walker: Walker
    gait: Gait
    settings: RHCSettings
    step_time: float
    horizon: HorizonPredictor
    linearization: OrbitLinearization
    designed: AimedOrbit
    shared: Shared
    paths: dict[int, OrbitPath] = field(default_factory=dict, compare=False)
    schedules: dict[float, DecisionSchedule] = field(default_factory=dict, compare=False)

    @classmethod
    def build(cls, walker: Walker, gait: Gait, settings: RHCSettings) -> RHCModel:
        """The model of a controller on ``walker`` walking ``gait`` with ``settings``."""
        s = settings
        predictor = make_predictor(walker, s.prediction)
        tracker = Tracker(walker, s.tracking, s.limits)
        w = np.asarray(s.weights, dtype=float)
        context = EstimationContext(w, predictor, tracker, s.tracking, float(walker.params.MT))
        family = s.family()
        horizon = HorizonPredictor(
            predictor, family, s.horizon.steps, gait.z2_final, gait.dz2_final, gait.step_time
        )
        box, regularization = _parameter_box(s, family, horizon)
        shared = Shared(predictor, tracker, point_mass_model(walker)[0], context, family, box, regularization)
        return cls._on_gait(walker, gait, s, shared)

    @classmethod
    def _on_gait(cls, walker: Walker, gait: Gait, settings: RHCSettings, shared: Shared) -> RHCModel:
        p, h = shared.predictor, settings.horizon
        horizon = HorizonPredictor(p, shared.family, h.steps, gait.z2_final, gait.dz2_final, gait.step_time)
        linearization = OrbitLinearization(gait, shared.family, p)
        designed = AimedOrbit.designed(gait, float(walker.params.MT))
        return cls(walker, gait, settings, float(gait.step_time), horizon, linearization, designed, shared)

    # ------------------------------------------------------------------ other gaits and durations
    def retarget(self, gait: Gait) -> RHCModel:
        """The model of ``gait`` (built once per gait object), with the gait's own step duration."""
        hit = self.shared.gaits.get(id(gait))
        if hit is None or hit[0] is not gait:
            hit = (gait, RHCModel._on_gait(self.walker, gait, self.settings, self.shared))
            self.shared.gaits[id(gait)] = hit
        return hit[1]

    def retimed(self, step_time: float) -> RHCModel:
        """The same model with steps of ``step_time`` (s), in (0, :data:`lcw.rhc.schedule.MAX_STEP_TIME`]."""
        ok = isinstance(step_time, (int, float)) and not isinstance(step_time, bool)
        if not (ok and np.isfinite(step_time) and 0.0 < step_time <= MAX_STEP_TIME):
            raise ControllerError(
                f"the step time of a step must be in (0, {MAX_STEP_TIME:g}] s, got {step_time!r} s"
            )
        return dataclasses.replace(self, step_time=float(step_time))

    # ------------------------------------------------------------------ what a decision needs
    @property
    def context(self) -> EstimationContext:
        """What the estimators know of the controller."""
        return self.shared.context

    @property
    def tracker(self) -> Tracker:
        """The legs' tracking (eq. 11) with its contact limits, on the nominal model."""
        return self.shared.tracker

    @property
    def family(self) -> ReferenceFamily:
        """The reference family of the present step."""
        return self.shared.family

    @property
    def u_max(self) -> float:
        """The torque bound of the plans (N m)."""
        return self.settings.limits.u_max

    def initial_state(self) -> RHCState:
        """The state before the first step: the belief in the model itself, the designed orbit aimed at."""
        belief = Belief(0.0, float(self.walker.params.MT), self.shared.predictor)
        for estimator in self.settings.estimators:
            belief = estimator.prepare(belief, self.context)
        return RHCState(belief, self.designed)

    def schedule(self, step_time: float | None = None) -> DecisionSchedule:
        """The instants of a step of ``step_time`` (s; None: :attr:`step_time`), made once per duration."""
        t_f = self.step_time if step_time is None else step_time
        schedule = self.schedules.get(t_f)
        if schedule is None:
            schedule = DecisionSchedule(
                t_f, self.settings.decisions, self.settings.check_intervals(), self.settings.overdue_delays()
            )
            self.schedules[t_f] = schedule
        return schedule

    def qps(self, step_time: float) -> tuple[LeastSquaresQP, LeastSquaresQP | None]:
        """The QP sized for a present step of ``step_time`` (s) and the horizon's steps of the orbit's, and
        the same with soft rows for the steps from unphysical plans
        (:attr:`lcw.rhc.GaussNewtonSettings.soft_rows`; None without). ProxSuite's result does not depend on
        the object's history: one object per size."""
        h, s = self.horizon, self.settings
        extra = h.predictor.max_samples(step_time) - h.predictor.max_samples(h.step_time)
        samples = h.samples_per_horizon() + max(0, extra)
        rows = h.dimension + sum(term.row_count(samples) for term in s.constraints)
        soft = s.solver.soft_rows if s.constraints else None
        return self._qp(rows, None), None if soft is None else self._qp(rows, soft)

    def _qp(self, rows: int, soft: Any) -> LeastSquaresQP:
        key = (rows, soft is not None)
        if key not in self.shared.qps:
            eps = self.settings.solver.qp_eps_abs
            self.shared.qps[key] = LeastSquaresQP(self.horizon.dimension, rows, eps_abs=eps, soft=soft)
        return self.shared.qps[key]

    def base_reference(
        self, t: float, eta: float, q: np.ndarray, dq: np.ndarray, a0: np.ndarray | None
    ) -> Reference:
        """The p = 0 member of the present step's family at t with ``eta`` s left, from the planning state
        (q, dq): to S2^f from the present leg state and (``a0``, at a mid-step decision) the present reference
        acceleration."""
        g = self.gait
        return self.family.build(t, eta, q[:2], dq[:2], a0, g.z2_final, g.dz2_final)

    def touchdown(
        self, seen: tuple[float, float] | None, t: float, q: np.ndarray, dq: np.ndarray
    ) -> Touchdown | None:
        """The impact that ended at t (s) with the measured state (q, dq), from the touchdown ``seen`` =
        (time s, swing angle q2 rad) (:class:`lcw.rhc.records.Touchdown`, the advance along the gait's
        cycle); None without a touchdown or for an instantaneous one."""
        if seen is None or not t > seen[0]:
            return None
        rotation = float(q[0] - seen[1])
        cycle = self.gait.cycle
        advance = np.zeros(2) if cycle is None else cycle.torso_advance(rotation)
        return Touchdown(t - seen[0], rotation, advance, np.array([q[2], dq[2]], dtype=float))

    def follow(self, orbit: AimedOrbit, belief: Belief) -> AimedOrbit:
        """The orbit aimed at after a change of belief (:class:`lcw.rhc.BeliefOrbit`; the same without
        one)."""
        target = self.settings.target
        if target is None:
            return orbit
        return target.follow(orbit, belief, lambda slope, mass: believed_predictor(self.context, slope, mass))

    def terms(self, context: TermContext) -> tuple[tuple[ObjectiveTerm, ...], tuple[ObjectiveTerm, ...]]:
        """The error terms and the effort terms of one decision, in the order of the settings."""
        error: list[ObjectiveTerm] = []
        effort: list[ObjectiveTerm] = []
        for objective in self.settings.objective:
            term = objective.term(context)
            if term is not None:
                (error if objective.on == "torso" else effort).append(term)
        return tuple(error), tuple(effort)

    def term_context(
        self, first: bool, transition: bool, anchor: np.ndarray | None, orbit: AimedOrbit
    ) -> TermContext:
        """What a decision tells its objective terms."""
        return TermContext(
            first, transition, anchor, self.u_max, self.context.weights, self.linearization, orbit
        )

    def problem(
        self,
        base: Reference,
        torso: np.ndarray,
        first: bool,
        anchor: np.ndarray | None,
        belief: Belief,
        orbit: AimedOrbit,
        transition: bool,
    ) -> DecisionProblem:
        """The decision problem at ``base.t0`` from the torso state ``torso`` with ``belief``, aiming at
        ``orbit`` (its S1^f less the belief's learned impact offset, :class:`lcw.rhc.ImpactEstimator`);
        ``anchor``: the P the torque change is measured from (None: p = 0)."""
        s = self.settings
        error, effort = self.terms(self.term_context(first, transition, anchor, orbit))
        intermediate = s.horizon.intermediate_weight if isinstance(s.horizon, TwoStepHorizon) else 0.0
        return DecisionProblem(
            base=base,
            torso=torso.copy(),
            first=first,
            disturbance=belief.disturbance,
            horizon=self.horizon.with_predictor(belief.predictor),
            target=Target(impact_target(orbit.target, belief), self.context.weights, intermediate),
            error_terms=error,
            effort_terms=effort,
            regularization=self.shared.regularization,
            box=self.shared.box,
            constraints=s.constraints,
            limits=s.limits,
            params=self.walker.params,
            slope_forces=any(capability(e, "slope_forces") for e in s.estimators),
        )

    def starting_point(self, orbit: AimedOrbit, transition: bool) -> StartingPoint:
        """The start of a decision's Gauss-Newton aiming at ``orbit``
        (:class:`lcw.rhc.guesses.StartingPoint`)."""
        s = self.settings
        shifted = any(capability(e, "shifted_start") for e in s.estimators)

        def guess(J_p: np.ndarray, du: np.ndarray, error: np.ndarray) -> np.ndarray:
            return self.orbit_guess(J_p, du, error, transition, orbit)

        return StartingPoint(self.linearization, s.first_guess, shifted, guess, orbit)

    def orbit_guess(
        self, J_p: np.ndarray, du: np.ndarray, error: np.ndarray, transition: bool, orbit: AimedOrbit
    ) -> np.ndarray:
        """P (the first step's parameters, the rest 0) of the first decision's least squares on the designed
        orbit's linearization within the bounds: ``||J_p p + error||_Q^2``, the effort terms' rows from the
        torque sensitivities du at the K samples, and ``||p||_R^2`` (J_p: torso-error Jacobian in p; error:
        the linearized torso error at p = 0, rad and rad/s)."""
        n = J_p.shape[1]
        sw = np.sqrt(self.context.weights)
        rows, rhs = [sw[:, None] * J_p], [-sw * error]
        _, effort = self.terms(self.term_context(True, transition, None, orbit))
        for term in effort:
            r = term.rows(Sensitivities(du), np.zeros(n))  # type: ignore[arg-type]
            if r is not None:
                rows.append(np.sqrt(r[2])[:, None] * r[0])
                rhs.append(np.sqrt(r[2]) * r[1])
        reg = self.shared.regularization[:n]
        A = np.vstack([*rows, np.diag(np.sqrt(reg + 1e-12))])
        b = np.concatenate([*rhs, np.zeros(n)])
        bound = self.shared.box.bound[:n]
        P = np.zeros(self.horizon.dimension)
        P[:n] = np.clip(np.linalg.lstsq(A, b, rcond=None)[0], -bound, bound)
        return P

    def tracking_law(self, reference: Reference, belief: Belief) -> TrackingLaw:
        """The law tracking ``reference`` between decisions: computed torque on the controller's model, or on
        the believed one (an estimator that adapts the tracking)."""
        s, shared = self.settings, self.shared
        adapted = any(capability(e, "adapts_tracking") for e in s.estimators)
        tracker = None if adapted else shared.tracker
        model: PointMassModel | None
        if tracker is None:  # the estimators that adapt the tracking need the compiled backend
            model = CompiledPredictor.require(belief.predictor, "an adapted tracking").model
        else:
            model = shared.law_model
        return TrackingLaw(reference, s.tracking, s.limits, tracker, model)

    # ------------------------------------------------------------------ the rescue's path
    def orbit_path(self, degree: int) -> OrbitPath:
        """The designed orbit's path (:class:`lcw.planning.virtual.OrbitPath`) of ``degree``, fitted once."""
        if degree not in self.paths:
            q, dq = self.linearization.path_samples()
            energy = np.array([self.walker.energy(a, b) for a, b in zip(q, dq, strict=True)])
            self.paths[degree] = OrbitPath.fit(q, energy, degree)
        return self.paths[degree]

    def energy_surplus(self, q: np.ndarray, dq: np.ndarray, degree: int) -> float:
        """The walker's energy at (q, dq) above the orbit's at the same stance angle (J)."""
        return self.walker.energy(q, dq) - float(self.orbit_path(degree).energy(float(q[0])))


def _parameter_box(
    s: RHCSettings, family: ReferenceFamily, horizon: HorizonPredictor
) -> tuple[ParameterBox, np.ndarray]:
    """The trust region, bounds and regularization of each entry of P (bumps by leg, end parameters)."""
    trust: list[float] = []
    bound: list[float] = []
    reg: list[float] = []
    for fam in [family] + ([horizon.next_family] if horizon.next_family is not None else []):
        for j in fam.bump_joints:
            trust += [s.bumps.trust[j]] * 2
            bound += [s.bumps.bound[j]] * 2
            reg += [s.solver.regularization] * 2
        if fam.end_parameters:
            assert s.step_end is not None
            trust += [s.step_end.trust] * 3
            bound += [s.step_end.bound] * 3
            reg += [s.step_end.weight] * 3
    end = slice(family.dimension - 3, family.dimension) if family.end_parameters else None
    return ParameterBox(np.array(trust), np.array(bound), end), np.array(reg)
