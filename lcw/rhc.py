"""The receding-horizon controller of section 5 (eqs. 11-20), an :class:`lcw.hybrid.Controller`.

Decision instants ``tau_k^i = t_k + i tau_c``, ``i = 0 .. N_c - 1``, ``tau_c = t_f / N_c``, with t_k the
start of step k: the simulator calls :meth:`RHCController.start_step` after each impact (decision i = 0)
and :meth:`RHCController.update` at each later instant that :meth:`RHCController.next_update` returns.

At each decision, with the remaining time ``eta = t_k + t_f - tau`` (eq. 13):

1. the family of eq. (14) is built from the present S2 and the present reference acceleration (the one
   applied just before, so the commanded acceleration, hence the torque, is continuous; at i = 0 the
   acceleration is free), see :mod:`lcw.reference`;
2. the decision vector ``P = (p_now[, p_next])`` (:mod:`lcw.horizon`) starts from the plan in force,
   expressed in the new family (exactly: the family is time consistent); at i = 0 from the next-step part
   of the last plan;
3. Gauss-Newton on eq. (20): predict the torso after the impact(s) of the horizon and the Jacobian (forward
   sensitivities, :mod:`lcw.prediction`), solve the linearized problem with ProxSuite (:mod:`lcw.qp`)::

       min  sum_m w_m ||psi+_m - S1^f||_Q^2  +  rho / (n_s u_max^2) sum_j |du_j/dP P|^2  +  ||P||_R^2
       s.t. trust region and bounds on P; at the n_s samples of the planned step(s), linearized:
            |u| <= u_max - margin,  F_n >= F_min,  |F_t| <= (mu - margin) F_n,
            no early impact (on the final approach q1 + q2 <= -clearance), dq1 + dq2 >= rate at impact

   (w = 1 for the last impact of the horizon, ``intermediate_weight`` for the first of two; R penalizes
   the end parameters), with a backtracking line search on the nonlinear objective, until the predicted
   error is below ``tolerance`` or Gauss-Newton stops improving;
4. the last iterate is the new plan if its nonlinear prediction is physical (|u| <= u_max, F_n > 0,
   |F_t| <= mu F_n at the samples, no early impact, the swing foot coming down, the impact pushing up
   with |F_x/F_y| <= mu and the trailing foot lifting off); otherwise the most accurate physical iterate,
   otherwise the previous plan is kept; a QP whose status is not PROXQP_SOLVED also keeps the best
   physical plan. Both count as failures (:class:`DecisionRecord`).

Defaults (why: notes/controller.md): one-step horizon, p = two bumps on each leg, N_c = 10, up to 8
Gauss-Newton steps at the first decision of a step and 4 later, Q = I, torque-change weight 1e-4.

Between decisions the legs track the plan by input-output linearization (:mod:`lcw.tracking`).
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field

import numpy as np

from lcw.compiled import compiled_model
from lcw.errors import ControllerError
from lcw.fast_hybrid import TrackingLaw, limit_fields
from lcw.gait import Gait
from lcw.horizon import HorizonPrediction, HorizonPredictor
from lcw.model import Walker
from lcw.prediction import Predictor, PredictorSettings
from lcw.qp import LeastSquaresQP
from lcw.reference import Reference, ReferenceFamily
from lcw.tracking import Tracker, TrackingGains


@dataclass(frozen=True)
class RHCSettings:
    """Settings of the receding-horizon controller.

    Attributes:
        decisions: N_c, decision instants per step (tau_c = t_f / N_c).
        family: the reference family of the present step (which entries p has).
        horizon: steps predicted per decision: 1 (eq. 20 as written) or 2 (see :mod:`lcw.horizon`).
        weights: diagonal of Q in eq. (20) for the (q3, dq3) errors (1/rad^2, s^2/rad^2).
        intermediate_weight: with a 2-step horizon, relative weight of the torso error after the first
            impact (the last impact has weight 1).
        torque_weight: weight rho of the torque-change penalty over the constraint samples: among plans
            that reach S1^f it prefers those that change the hip torques least (zero on the orbit, P = 0).
        end_weight: weight of the squared end parameters (per rad^2 and (rad/s)^2) in R.
        regularization: weight of ||P||^2 on the other entries (1/rad^2), keeps the QP strictly convex.
        iterations: largest number of Gauss-Newton steps (QP solves) per decision.
        first_iterations: the same for the first decision of a step (where the big corrections are made).
        tolerance: stop Gauss-Newton when the predicted torso error (RMS of the weighted q3, dq3 errors
            after the last impact of the horizon) is below this.
        trust_region: largest change in one Gauss-Newton step of the (stance-leg bumps, swing-leg bumps,
            end parameters) entries of P (rad, rad, rad or rad/s). The swing leg is light: its bumps are a
            cheap lever and may move further.
        p_bound: bounds |P| <= p_bound on the same three groups of entries.
        u_max: torque bound (N m); mu: friction coefficient; a plan is accepted only if its prediction
            respects them and F_n > 0.
        torque_margin, friction_margin, min_normal_force: the QP plans with u_max - torque_margin (N m),
            mu - friction_margin and F_n >= min_normal_force (N), to absorb linearization and sampling.
        guard_clearance: at the samples before the planned impact where the swing foot is ahead (q1 > q2),
            q1 + q2 <= -guard_clearance (rad): the swing foot stays above the ground, no early impact.
        min_approach_rate: dq1 + dq2 >= this at the planned impact (rad/s): the swing foot comes down.
        constraints: include the linearized torque and contact constraints in the QP.
        tracking: gains of the leg tracking; predictor: resolution of the prediction.
        qp_eps_abs: ProxSuite absolute tolerance.
        check_interval: between decision instants, every this many s (since the step's start) the leg
            tracking error of the plan in force is checked, and a decision is made at once when it exceeds
            ``replan_threshold`` (event-triggered re-planning, e.g. after a push); 0 (default) disables.
        replan_threshold: (|z2 - z2_ref| in rad, |dz2 - dz2_ref| in rad/s), largest over the two legs; an
            error above either triggers the extra decision.
        min_replan_time: no event-triggered decision when less than this remains before the planned impact
            (s): a plan restarted at a disturbed (or noisy) state over a very short remaining time needs very
            large accelerations.
        plan_from_reference: at a mid-step decision whose measured leg state is within ``replan_threshold``
            of the reference in force, the new reference starts at the reference's (z2, dz2) rather than the
            measured ones (the tracker's PD removes the small difference): noise on the measured leg state
            then does not enter the plan. Larger errors (pushes) start from the measured state as before.
        hold_end_velocity: past the planned impact (an impact that comes late) the legs track the end
            velocity (zero reference acceleration) instead of the reference's end acceleration, so that the
            swing foot, planned to come down at dq1 + dq2 >= min_approach_rate, keeps coming down (default;
            False: the reference's own extrapolation, which can lift the swing foot again after a graze:
            notes/robustness.md).
        disturbance_observer: estimate a constant disturbance torque delta (N m) on the unactuated row,
            ``a^T (M ddq + N + G) = delta`` (what the model misses in the angular-momentum balance about the
            stance foot: a torso-mass error, a slope), and predict with it (offset-free prediction,
            notes/observer.md). At each mid-step decision the torso state the plan in force predicts for
            now (re-predicted from the previous decision's measured torso state with the previous delta)
            is compared with the measured one and delta moves by ``observer_gain`` times the Gauss-Newton
            step of that discrepancy (least squares over q3, dq3 with the ``weights``); delta is kept
            across impacts. Off by default.
        observer_gain: fraction of the Gauss-Newton step taken per decision, in (0, 1].
        disturbance_bound: |delta| <= this (N m).
        disturbance_rate: largest change of delta at one decision (N m); inf: none. A push (a velocity
            jump) looks like a huge torque over one decision interval; this keeps the plans from reacting
            to it (the defaults 15 N m and 0.5 N m per decision: notes/observer.md).
        estimate_torso_mass: adaptive prediction (notes/adaptive.md): estimate the torso mass MT (kg) the
            predictions use (the dynamics are linear in the point masses). At each mid-step decision the
            torso is re-predicted from the previous decision's measured state over the elapsed interval with
            the estimate and with the estimate +/- ``torso_mass_fd_step`` (central difference), and MT moves
            by ``torso_mass_gain`` times the Gauss-Newton step of the (q3, dq3) discrepancy (least squares
            with the ``weights``), limited to ``torso_mass_rate`` per decision and to ``torso_mass_bounds``;
            the decision's predictions (and their impact maps) then use the estimate. Kept across impacts.
            The leg tracking stays on the controller's model unless ``adapt_tracking``. Needs the compiled
            prediction backend (:class:`lcw.errors.ControllerError` otherwise). Off by default.
        torso_mass_bounds: (low, high) relative to the model's MT: low MT_model <= MT <= high MT_model,
            0 < low <= 1 <= high < inf (dimensionless).
        torso_mass_rate: largest change of the MT estimate at one decision (kg); inf: none.
        torso_mass_gain: fraction of the Gauss-Newton step taken per decision, in (0, 1].
        torso_mass_fd_step: central-difference step of the torso-prediction derivative in MT (kg), > 0.
        torso_mass_memory: forgetting factor lambda in [0, 1) of the accumulated information
            ``I <- lambda I + J^T W J`` (dimensionless; recursive least squares over the past intervals,
            which weighs each interval by how much it tells about MT); 0: the Gauss-Newton step of the last
            interval alone (noisier: notes/adaptive.md; default 0.9).
        torso_mass_gate: an interval whose own Gauss-Newton step ``|J^T W r| / (J^T W J)`` exceeds this
            (kg) is not used (a push, a velocity jump, reads as a huge mass error over one interval:
            measured +24 kg for a 3.5 N s hip push); inf: none.
        adapt_tracking: with ``estimate_torso_mass``, the leg tracking's computed torque also uses the
            estimated point-mass model (the law :meth:`RHCController.compiled_law` gives, which
            :meth:`RHCController.torque` then evaluates too, so both integrators follow the same law). Off by
            default (the tracker stays on the controller's model).
        state_estimate: decisions plan from an estimate of (S1, S2)(tau_k^i) instead of the measured state
            (against sensor noise, notes/noise.md): the state the plan in force predicts for tau_k^i,
            S^(tau_k^i | tau_k^(i-1)) (legs on their reference, torso by eq. 18's prediction from the state
            the previous decision planned from; at the first decision of a step, through the impact map
            at the actual impact time), moved toward the measurement by ``estimate_gain`` times the
            innovation (measured minus predicted) of each sub-state whose innovation is within
            ``replan_threshold``; a larger innovation (a push) is taken as measured. Supersedes
            ``plan_from_reference``. Off by default; on the model's own orbit the prediction equals the
            measurement (to the prediction's accuracy), so the orbit and its multipliers do not change.
        estimate_gain: (S2 legs, S1 torso) fractions of the innovation taken, each in [0, 1]
            (dimensionless; 1: the measured sub-state; legs 0: the reference, which the tracker enforces).
        midstep_torque_weight: the torque-change weight rho of the decisions i >= 1 of a step (None: the
            same ``torque_weight`` as the first decision). Late in a step the levers of p are weak, and a
            deadbeat re-plan of a small (e.g. noise-made) predicted error costs torques near u_max; a larger
            weight there leaves part of it to the next step's first decision (notes/noise.md). It changes
            the dominant multiplier (4e-5 -> 0.04 with 1.0), not the orbit.
        full_state_first_guess: when even the warm start of a step's first decision is predicted to fall
            (no gradient to follow), its first guess is the linearization of psi+ (eq. 19) on the designed
            orbit in the deviation of the whole post-impact state, torso S1 *and* legs S2 (the start of
            the p = 0 reference), from the orbit's, instead of the torso's alone. After a step whose end
            was moved (free step end, notes/push.md) the legs start off the orbit, and the torso-only guess
            falls too. Acts only on fallen predictions (never on or near the orbit). Off by default.
        next_step_weight: with a 1-step horizon, weight (relative to the last impact's, dimensionless) of a
            look-ahead term on the whole post-impact state: the torso error after the *next* impact that the
            next step's p = 0 reference would leave, linearized on the designed orbit,
            ``J_x (S1+ - S1^f) + J_s (S2+ - S2*)`` (the derivatives of ``full_state_first_guess``). A free
            step end moves S2+ (the impact map's velocities depend on the step angle), which the torso
            target alone does not see. 0 (default): none. Zero on the orbit.
        best_first_start: with a disturbance delta != 0, the first decision of a step starts Gauss-Newton from
            the candidate whose prediction stands with the smallest torso error among the warm start P and
            P + s g (s = 1, 1/2, 1/4), g the linear guess on the designed orbit for delta alone (the shift of
            the periodic plan that delta asks for). Under a persistent disturbance (a slope: notes/slope.md)
            the periodic plan is not p = 0, and p = 0 may be predicted to fall. With it, the fallback first
            guess (used when even the start falls) also includes delta. Off by default.
        disturbance_median: with ``disturbance_observer``, delta moves toward the median of this interval's
            own estimate, the previous interval's and delta itself (before ``disturbance_rate``): a push (a
            velocity jump) reads as one outlying interval and is ignored, a persistent torque (a slope) is
            taken after two intervals that agree, so the rate limit can be lifted (notes/slope.md). Off by
            default.
        slope_forces: read the disturbance delta the decision plans with as a ground slope gamma (the tilted
            gravity's torque about the stance foot, ``delta = M g sin(gamma) y_c``): the stance-foot
            tangential force of the predictions, which a torque on the torso leaves unchanged, gets the
            slope's gravity component ``-M g sin(gamma) = -delta / y_c`` (N; y_c the centre-of-mass height
            at each sample, m) in the QP's friction rows and the physical check (notes/slope.md). No effect
            at delta = 0. Off by default.
    """

    decisions: int = 10
    family: ReferenceFamily = field(default_factory=ReferenceFamily)
    horizon: int = 1
    weights: tuple[float, float] = (1.0, 1.0)
    intermediate_weight: float = 0.01
    torque_weight: float = 1e-4
    end_weight: float = 1e-3
    regularization: float = 1e-10
    iterations: int = 4
    first_iterations: int = 8
    tolerance: float = 1e-8
    trust_region: tuple[float, float, float] = (0.1, 0.3, 0.3)
    p_bound: tuple[float, float, float] = (0.4, 1.0, 1.0)
    u_max: float = 150.0
    mu: float = 0.8
    torque_margin: float = 10.0
    friction_margin: float = 0.1
    min_normal_force: float = 10.0
    guard_clearance: float = 1e-3
    min_approach_rate: float = 0.1
    constraints: bool = True
    tracking: TrackingGains = field(default_factory=TrackingGains)
    predictor: PredictorSettings = field(default_factory=lambda: PredictorSettings(max_step=0.01))
    qp_eps_abs: float = 1e-9
    check_interval: float = 0.0
    replan_threshold: tuple[float, float] = (0.01, 0.1)
    min_replan_time: float = 0.1
    hold_end_velocity: bool = True
    plan_from_reference: bool = False
    disturbance_observer: bool = False
    observer_gain: float = 1.0
    disturbance_bound: float = 15.0
    disturbance_rate: float = 0.5
    estimate_torso_mass: bool = False
    torso_mass_bounds: tuple[float, float] = (0.5, 2.0)
    torso_mass_rate: float = 0.5
    torso_mass_gain: float = 1.0
    torso_mass_fd_step: float = 0.01
    torso_mass_memory: float = 0.9
    torso_mass_gate: float = 5.0
    adapt_tracking: bool = False
    state_estimate: bool = False
    estimate_gain: tuple[float, float] = (0.0, 0.3)
    midstep_torque_weight: float | None = None
    full_state_first_guess: bool = False
    next_step_weight: float = 0.0
    best_first_start: bool = False
    disturbance_median: bool = False
    slope_forces: bool = False

    def __post_init__(self) -> None:
        if not isinstance(self.decisions, int) or self.decisions < 1:
            raise ControllerError(
                f"the number of decisions per step N_c must be an integer >= 1, got {self.decisions}"
            )
        if self.horizon not in (1, 2):
            raise ControllerError(f"the horizon must be 1 or 2 steps, got {self.horizon}")
        w = self.weights
        if len(w) != 2 or any(not (x >= 0 and math.isfinite(x)) for x in w) or sum(w) == 0:
            raise ControllerError(f"weights must be two non-negative numbers, not both 0, got {w}")
        checks = {
            "intermediate_weight": self.intermediate_weight >= 0,
            "regularization": self.regularization >= 0,
            "torque_weight": self.torque_weight >= 0,
            "end_weight": self.end_weight >= 0,
            "iterations": self.iterations >= 1,
            "first_iterations": self.first_iterations >= 1,
            "tolerance": self.tolerance > 0,
            "trust_region": len(self.trust_region) == 3 and min(self.trust_region) > 0,
            "p_bound": len(self.p_bound) == 3 and min(self.p_bound) > 0,
            "u_max": self.u_max > 0,
            "mu": self.mu > 0,
            "torque_margin": 0 <= self.torque_margin < self.u_max,
            "friction_margin": 0 <= self.friction_margin < self.mu,
            "min_normal_force": self.min_normal_force >= 0,
            "guard_clearance": self.guard_clearance >= 0,
            "min_approach_rate": self.min_approach_rate > 0,
            "qp_eps_abs": self.qp_eps_abs > 0,
            "check_interval": self.check_interval >= 0 and math.isfinite(self.check_interval),
            "replan_threshold": len(self.replan_threshold) == 2
            and all(x > 0 and math.isfinite(x) for x in self.replan_threshold),
            "min_replan_time": self.min_replan_time >= 0 and math.isfinite(self.min_replan_time),
            "observer_gain": 0 < self.observer_gain <= 1,
            "disturbance_bound": self.disturbance_bound > 0 and math.isfinite(self.disturbance_bound),
            "disturbance_rate": self.disturbance_rate > 0,
            "torso_mass_bounds": len(self.torso_mass_bounds) == 2
            and 0 < self.torso_mass_bounds[0] <= 1 <= self.torso_mass_bounds[1] < math.inf,
            "torso_mass_rate": self.torso_mass_rate > 0,
            "torso_mass_gain": 0 < self.torso_mass_gain <= 1,
            "torso_mass_fd_step": self.torso_mass_fd_step > 0 and math.isfinite(self.torso_mass_fd_step),
            "torso_mass_memory": 0 <= self.torso_mass_memory < 1,
            "torso_mass_gate": self.torso_mass_gate > 0,
            "estimate_gain": len(self.estimate_gain) == 2 and all(0 <= x <= 1 for x in self.estimate_gain),
            "midstep_torque_weight": self.midstep_torque_weight is None
            or (self.midstep_torque_weight >= 0 and math.isfinite(self.midstep_torque_weight)),
            "next_step_weight": self.next_step_weight >= 0 and math.isfinite(self.next_step_weight),
        }
        for name, ok in checks.items():
            if not ok:
                raise ControllerError(f"RHCSettings.{name} out of range: {getattr(self, name)!r}")
        if self.disturbance_median and not self.disturbance_observer:
            raise ControllerError("RHCSettings.disturbance_median needs disturbance_observer=True")
        if self.adapt_tracking and not self.estimate_torso_mass:
            raise ControllerError("RHCSettings.adapt_tracking needs estimate_torso_mass=True")
        if self.next_step_weight > 0 and self.horizon != 1:
            raise ControllerError("RHCSettings.next_step_weight needs the 1-step horizon (horizon=1)")
        if self.family.end_parameters and self.horizon == 1 and self.end_weight == 0:
            raise ControllerError("end parameters with a 1-step horizon need end_weight > 0")


@dataclass
class DecisionRecord:
    """One decision of the controller.

    Attributes:
        step: step index; index: i of tau_k^i; t: time (s); eta: remaining time (s).
        iterations: QPs solved.
        failed: a QP failed or no iterate was physical (the best physical plan, or the previous one, was
            kept).
        status: last QP status, "converged" (nothing to do) or what was kept.
        predicted_error: torso error (RMS over q3, dq3 of the weighted errors) of the plan in force after the
            last impact of the horizon; initial_error: the same for the starting plan.
        next_impact_error: the same after the next impact.
        p: the decision vector P of the plan in force.
        peak_torque: largest |u| on the plan's samples (N m).
        wall_time: time spent in the decision (s).
        disturbance: the disturbance torque delta on the unactuated row the decision planned with (N m;
            0 without ``disturbance_observer``).
        torso_mass: the torso mass MT the decision's predictions used (kg): the model's, or the estimate
            with ``estimate_torso_mass``.
    """

    step: int
    index: int
    t: float
    eta: float
    iterations: int
    failed: bool
    status: str
    predicted_error: float
    initial_error: float
    next_impact_error: float
    p: np.ndarray
    peak_torque: float
    wall_time: float
    disturbance: float = 0.0
    torso_mass: float = math.nan


class RHCController:
    """Receding-horizon controller (section 5) for a designed gait; implements :class:`lcw.hybrid.Controller`.

    Attributes:
        decisions: the :class:`DecisionRecord` of every decision so far.
        qp: the one :class:`lcw.qp.LeastSquaresQP` (ProxSuite object) reused by all decisions.
    """

    def __init__(self, walker: Walker, gait: Gait, settings: RHCSettings | None = None) -> None:
        self.walker = walker
        self.gait = gait
        self.settings = settings or RHCSettings()
        s = self.settings
        self.family = s.family
        self.predictor = Predictor(walker, s.predictor)
        self.horizon = HorizonPredictor(
            self.predictor, self.family, s.horizon, gait.z2_final, gait.dz2_final, gait.step_time
        )
        self.tracker = Tracker(walker, s.tracking)
        self.t_f = gait.step_time
        self.tau_c = self.t_f / s.decisions
        self.target = np.asarray(gait.torso_post, dtype=float)
        self._w = np.asarray(s.weights, dtype=float)
        n = self.horizon.dimension
        rows = n + (6 * self.horizon.samples_per_horizon() + 1 if s.constraints else 0)
        self.qp = LeastSquaresQP(n, rows, eps_abs=s.qp_eps_abs)
        reg = np.full(n, s.regularization)
        if self.family.end_parameters:
            n_end = 3
            start = self.family.dimension - n_end
            reg[start : start + n_end] = s.end_weight
        self._reg = reg
        group = np.zeros(n, int)  # 0: stance-leg bump, 1: swing-leg bump, 2: end parameter
        col = 0
        for fam in [self.family] + (
            [self.horizon.next_family] if self.horizon.next_family is not None else []
        ):
            for j in fam.bump_joints:
                group[col : col + 2] = j
                col += 2
            if fam.end_parameters:
                group[col : col + 3] = 2
                col += 3
        self._trust = np.asarray(s.trust_region, dtype=float)[group]
        self._bound = np.asarray(s.p_bound, dtype=float)[group]
        self.decisions: list[DecisionRecord] = []
        self._step = -1
        self._t_k = 0.0
        self._i = 0
        self._ref: Reference | None = None
        self._plan: HorizonPrediction | None = None
        self._P: np.ndarray | None = None
        self._nominal: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._nominal_state: tuple[np.ndarray, ...] | None = None  # of _state_guess
        self.triggered: list[float] = []
        """Times (s) of the event-triggered extra decisions (``check_interval``)."""
        self.disturbance = 0.0
        """The estimated disturbance torque delta on the unactuated row (N m, ``disturbance_observer``)."""
        self._observation: tuple | None = None  # (step, t, measured torso, delta, reference in force)
        self.torso_mass = float(walker.params.MT)
        """The torso mass MT the predictions use (kg): the model's, or the estimate (``estimate_torso_mass``)."""
        self._mass_observation: tuple | None = None  # (step, t, measured torso, MT, delta, reference)
        self._rho = s.torque_weight  # torque-change weight of the decision being made
        self._planned_from: tuple[int, float, np.ndarray] | None = None  # (step, t, torso S1 planned from)
        self._nominal_delta: np.ndarray | None = None  # d psi+/d(delta) on the designed orbit
        self._raw_disturbance: float | None = None  # the last interval's own estimate (disturbance_median)
        if s.estimate_torso_mass:
            self._init_torso_mass_estimate()

    # ------------------------------------------------------------------ Controller protocol
    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Impact (or start): new step, decision i = 0."""
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        if self.settings.state_estimate:
            q, dq = self._estimated_state(t, q, dq, impact=True)
        self._step += 1
        self._t_k = t
        self._i = 0
        self._decide(t, q, dq, first=True)

    def next_update(self, t: float) -> float | None:
        """Next decision instant tau_k^i > t (i < N_c). Past the last one, the instants continue every
        tau_c beyond the planned impact without deciding anything: if the impact comes late they keep the
        simulator's integration segments short. With ``check_interval`` > 0 the tracking-error check
        instants t_k + j check_interval (before the planned impact) come in between."""
        i = max(self._i + 1, int(math.floor((t - self._t_k) / self.tau_c + 1e-9)) + 1)
        t_next = self._t_k + i * self.tau_c
        h = self.settings.check_interval
        if h > 0:
            j = int(math.floor((t - self._t_k) / h + 1e-9)) + 1
            t_check = self._t_k + j * h
            if t_check < self._t_k + self.t_f - 1e-9 and t_check < t_next - 1e-9:
                return t_check
        return t_next

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Decision instant tau_k^i, or a tracking-error check instant (``check_interval``)."""
        q, dq = np.asarray(q, float), np.asarray(dq, float)
        k = (t - self._t_k) / self.tau_c
        if abs(k - round(k)) <= 1e-6:  # a decision instant
            self._i = int(round(k))
            if self.settings.state_estimate:
                qd, dqd = self._estimated_state(t, q, dq, impact=False)
            else:
                qd, dqd = self._planning_state(t, q, dq)
            self._decide(t, qd, dqd, first=False)
            return
        eta = self._t_k + self.t_f - t
        if (
            self._ref is not None
            and eta >= self.settings.min_replan_time
            and self._tracking_error_exceeds(t, q, dq)
        ):
            self.triggered.append(t)
            self._decide(t, q, dq, first=False)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """Tracking torque of the plan in force (N m)."""
        if self._ref is None:
            raise ControllerError("torque() called before start_step()")
        if self.settings.adapt_tracking:
            return self._adapted_torque(t, q, dq)
        z, v, a = self._reference_at(t)
        return self.tracker.torque(q, dq, z, v, a)

    def compiled_law(self, t: float) -> TrackingLaw | None:
        """The law :meth:`torque` follows from t until the next decision, for the simulator's compiled
        integrator (:class:`lcw.hybrid.CompiledLawController`): the computed torque of the reference in force
        on this controller's point-mass model, with the feedback scaled to the tracker's
        :class:`~lcw.tracking.TrackingLimits` if it has them. None when the torque is anything else (other
        tracker options, a subclassed tracker or limits, an overridden torque) or the walker is not a
        point-mass walker."""
        from lcw.tracking import TrackingLimits

        g = self.tracker.gains
        lim = g.limits
        plain = (
            type(self).torque is RHCController.torque
            and getattr(type(self), "_reference_at", None) is getattr(RHCController, "_reference_at", None)
            and type(self.tracker) is Tracker
            and (lim is None or type(lim) is TrackingLimits)
            and g == TrackingGains(g.frequency, g.damping, lim)
        )
        if self._ref is None or not plain:
            return None
        if not hasattr(self, "_law_model"):
            self._law_model = compiled_model(self.walker)[0]
        if self._law_model is None:
            return None
        ref = self._ref
        hold = bool(getattr(self.settings, "hold_end_velocity", False))
        return TrackingLaw(
            ref.coefficients, ref.t0, ref.eta, g.kp, g.kd, self._tracking_model(), hold_end_velocity=hold,
            **limit_fields(lim),
        )  # fmt: skip

    # ------------------------------------------------------------------ robustness helpers
    def _reference_at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(z2, dz2, ddz2) of the reference in force; past its end with ``hold_end_velocity``, the end
        velocity held (zero acceleration)."""
        ref = self._ref
        if self.settings.hold_end_velocity and t > ref.t_end:
            z, v, _ = ref.evaluate(ref.t_end)
            return z + v * (t - ref.t_end), v, np.zeros(2)
        return ref.evaluate(t)

    def _planning_state(self, t: float, q: np.ndarray, dq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The state a mid-step decision plans from (``plan_from_reference``): the reference's leg state
        with the measured torso state when the legs are within ``replan_threshold`` of it, else (q, dq)."""
        if (
            not self.settings.plan_from_reference
            or self._ref is None
            or t >= self._ref.t_end
            or self._tracking_error_exceeds(t, q, dq)
        ):
            return q, dq
        z, v, _ = self._ref.evaluate(t)
        return np.array([z[0], z[1], q[2]]), np.array([v[0], v[1], dq[2]])

    def _predicted_state(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """(q, dq) the plan in force predicts for time t of its step: the legs on their reference (with
        ``hold_end_velocity`` past its end), the torso by the prediction of eq. (18) from the torso state
        the decision that made the plan started from (past the planned impact, extrapolated with the
        single-support torso acceleration at the held leg velocity). None without such a plan."""
        prev = self._planned_from
        ref = self._ref
        if ref is None or prev is None or prev[0] != self._step:
            return None
        _, t_prev, torso = prev
        t_end = ref.t_end
        t_pred = min(t, t_end)
        if t_pred > t_prev:
            out = self.predictor.torso_at(ref, torso, t_prev, t_pred, self.disturbance)
            if out is None:
                return None
            x3 = out[0]
        else:
            x3 = torso.copy()
        z, v, _ = self._reference_at(t)
        if t > t_end:
            ze, ve, ae = ref.evaluate(t_end)
            a_end = np.zeros(2) if self.settings.hold_end_velocity else ae
            dd3 = self.tracker.solve(np.array([*ze, x3[0]]), np.array([*ve, x3[1]]), a_end)[1]
            h = t - t_end
            x3 = np.array([x3[0] + x3[1] * h + 0.5 * dd3 * h * h, x3[1] + dd3 * h])
        return np.array([z[0], z[1], x3[0]]), np.array([v[0], v[1], x3[1]])

    def _estimated_state(
        self, t: float, q: np.ndarray, dq: np.ndarray, impact: bool
    ) -> tuple[np.ndarray, np.ndarray]:
        """``state_estimate``: the state a decision at t plans from, given the measured (q, dq) (for
        ``impact``, the post-impact state of the step starting at t; the prediction is then mapped through
        the impact map, eqs. 7-10). Each sub-state (legs S2, torso S1) whose innovation, measured minus
        predicted, is within ``replan_threshold`` is the prediction plus ``estimate_gain`` times the
        innovation; otherwise (or without a prediction) it is the measurement."""
        pred = self._predicted_state(t)
        if pred is None:
            return q, dq
        if impact:
            imp = self.predictor.impact(*pred)
            pred = (imp.q_plus, imp.dq_plus)
        qp, dqp = pred
        rq, rdq = q - qp, dq - dqp
        ez, ev = self.settings.replan_threshold
        out_q, out_dq = q.copy(), dq.copy()
        for idx, gain in zip((slice(0, 2), slice(2, 3)), self.settings.estimate_gain, strict=True):
            if np.max(np.abs(rq[idx])) <= ez and np.max(np.abs(rdq[idx])) <= ev:
                out_q[idx] = qp[idx] + gain * rq[idx]
                out_dq[idx] = dqp[idx] + gain * rdq[idx]
        return out_q, out_dq

    def _tracking_error_exceeds(self, t: float, q: np.ndarray, dq: np.ndarray) -> bool:
        """|z2 - z2_ref| or |dz2 - dz2_ref| (largest over the legs) above ``replan_threshold``."""
        z, v, _ = self._reference_at(t)
        ez, ev = self.settings.replan_threshold
        return bool(np.max(np.abs(q[:2] - z)) > ez or np.max(np.abs(dq[:2] - v)) > ev)

    # ------------------------------------------------------------------ statistics
    def step_statistics(self, step: int) -> tuple[int, int]:
        """(QP solves, failed decisions) during step ``step``."""
        ds = [d for d in self.decisions if d.step == step]
        return sum(d.iterations for d in ds), sum(1 for d in ds if d.failed)

    def decision_times(self) -> list[float]:
        """Wall-clock time of every decision so far (s)."""
        return [d.wall_time for d in self.decisions]

    # ------------------------------------------------------------------ the decision
    @property
    def reference(self) -> Reference | None:
        """The leg reference in force."""
        return self._ref

    def _error(self, plan: HorizonPrediction, which: int = -1) -> float:
        if plan.fell:
            return math.inf
        e = plan.torso_plus[which] - self.target
        return float(np.sqrt(np.sum(self._w * e**2) / np.sum(self._w)))

    def _violation(self, plan: HorizonPrediction) -> float:
        """How far the nonlinear prediction is from physical (0: physical; inf: it falls).

        The largest of: torque excess over u_max (relative), pulling normal force and friction excess
        (relative to the weight), and 1 for an early impact, a swing foot not coming down, an impact that
        pulls or slips, or a trailing foot that does not lift off.
        """
        if plan.fell:
            return math.inf
        s = self.settings
        if not s.constraints:
            return 0.0
        weight = self.walker.params.total_mass * self.walker.params.g
        fx, fy = self._sample_forces(plan).T
        parts = [
            (float(np.max(np.abs(plan.sample_u))) - s.u_max) / s.u_max,
            float(np.max(-fy)) / weight,
            float(np.max(np.abs(fx) - s.mu * fy)) / weight,
        ]
        if np.any(self._early_crossings(plan)) or not plan.end_rate > 0.0:
            parts.append(1.0)
        for st in plan.steps:
            if st.impact is None or not st.impact.lifts_off or not st.impact.friction_ratio <= s.mu:
                parts.append(1.0)
        worst = max(parts)
        return worst if worst > 0.0 else 0.0

    def _feasible(self, plan: HorizonPrediction) -> bool:
        """The nonlinear prediction is physical: |u| <= u_max, F_n > 0 and |F_t| <= mu F_n at its samples,
        no early impact, the swing foot comes down, the impact pushes up without slipping and the trailing
        foot lifts off."""
        return not plan.fell and self._violation(plan) == 0.0

    @staticmethod
    def _final_approach(plan: HorizonPrediction) -> np.ndarray:
        """Mask of the samples of each step's final approach: the longest run of samples just before the
        planned impact with the swing foot ahead (q1 > q2) and above the ground (q1 + q2 < 0)."""
        zq = plan.sample_q
        k = zq.shape[0]
        mask = np.zeros(k, bool)
        ends = np.flatnonzero(plan.sample_last)
        for e in ends:
            j = e - 1
            while j >= 0 and not plan.sample_last[j] and zq[j, 0] > zq[j, 1] and zq[j, 0] + zq[j, 1] < 0.0:
                mask[j] = True
                j -= 1
        return mask

    @staticmethod
    def _early_crossings(plan: HorizonPrediction) -> np.ndarray:
        """Samples where the planned swing foot, ahead (q1 > q2), reaches the ground from above (q1 + q2
        crosses 0 upward) before the planned impact: the simulator would see an early impact there."""
        zq = plan.sample_q
        total = zq[:, 0] + zq[:, 1]
        ahead = zq[:, 0] > zq[:, 1]
        prev_ok = np.concatenate([[False], ~plan.sample_last[:-1]])  # j-1 in the same step
        prev_total = np.concatenate([[0.0], total[:-1]])
        return prev_ok & ~plan.sample_last & ahead & (prev_total < 0.0) & (total >= 0.0)

    def _objective(self, plan: HorizonPrediction, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Stacked weighted least squares (A, b, weights) of one Gauss-Newton step around P."""
        s = self.settings
        m = plan.torso_plus.shape[0]
        rows, rhs, wts = [], [], []
        for k in range(m):
            J = plan.jacobians[k]
            r = plan.torso_plus[k] - self.target
            rows.append(J)
            rhs.append(J @ P - r)
            wts.append(self._w * (1.0 if k == m - 1 else s.intermediate_weight))
        look = self._next_step_rows(plan, P)
        if look is not None:
            rows.append(look[0])
            rhs.append(look[1])
            wts.append(look[2])
        k_s = plan.sample_du.shape[0]
        if self._rho > 0 and k_s:
            du = plan.sample_du.reshape(-1, P.shape[0])
            rows.append(du)
            rhs.append(np.zeros(du.shape[0]))
            wts.append(np.full(du.shape[0], self._rho / (k_s * s.u_max**2)))
        return np.vstack(rows), np.concatenate(rhs), np.concatenate(wts)

    def _constraint_rows(
        self, plan: HorizonPrediction, P: np.ndarray, freeze_end: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Rows l <= C P <= u: trust region and bounds on P, then the sample constraints linearized at P.

        A sample row already violated at P is relaxed to "no worse than now", so P itself is feasible and
        the QP always is; the nonlinear check then decides whether the plan is physical. ``freeze_end``
        keeps the end parameters where they are (used while planning one step ahead only).
        """
        s = self.settings
        n = P.shape[0]
        u_lim = s.u_max - s.torque_margin
        mu = s.mu - s.friction_margin
        up_p = np.minimum(P + self._trust, self._bound)
        lo_p = np.minimum(np.maximum(P - self._trust, -self._bound), up_p)
        if freeze_end and self.family.end_parameters:
            e = slice(self.family.dimension - 3, self.family.dimension)
            lo_p[e] = up_p[e] = P[e]
        rows, lo, up = [np.eye(n)], [lo_p], [up_p]
        if s.constraints:
            far = math.inf  # one-sided rows
            du, u0 = plan.sample_du, plan.sample_u
            dF, F0 = plan.sample_dforce, self._sample_forces(plan)
            lin = [
                (du[:, 0], u0[:, 0], -u_lim, u_lim),
                (du[:, 1], u0[:, 1], -u_lim, u_lim),
                (dF[:, 1], F0[:, 1], s.min_normal_force, far),
                (dF[:, 0] - mu * dF[:, 1], F0[:, 0] - mu * F0[:, 1], -far, 0.0),
                (dF[:, 0] + mu * dF[:, 1], F0[:, 0] + mu * F0[:, 1], 0.0, far),
            ]
            # No early impact: on the final approach (the samples before the planned impact where the swing
            # foot is ahead, q1 > q2, and above the ground, q1 + q2 < 0) it stays above the ground
            # (exact rows: z2 is affine in P).
            zq = plan.sample_q
            ahead = self._final_approach(plan)
            dsum = plan.sample_dz2[:, 0] + plan.sample_dz2[:, 1]
            dsum = np.where(ahead[:, None], dsum, 0.0)
            lin.append((dsum, np.where(ahead, zq[:, 0] + zq[:, 1], 0.0), -far, -s.guard_clearance))
            # The swing foot comes down at the planned impact: dq1 + dq2 >= min_approach_rate.
            lin.append((plan.d_end_rate[None], np.array([plan.end_rate]), s.min_approach_rate, far))
            for D, v0, lo_v, up_v in lin:
                c0 = v0 - D @ P
                rows.append(D)
                lo.append(np.minimum(lo_v, v0) - c0)
                up.append(np.maximum(up_v, v0) - c0)
            pad = self.qp.n_in - (n + 6 * u0.shape[0] + 1)
            if pad > 0:  # fewer samples than the QP was sized for (short horizons): unused rows
                rows.append(np.zeros((pad, n)))
                lo.append(-np.ones(pad))
                up.append(np.ones(pad))
        C, lo_c, up_c = np.vstack(rows), np.concatenate(lo), np.concatenate(up)
        return (*self._drop_redundant(C, lo_c, up_c, lo_p, up_p, n),)

    @staticmethod
    def _drop_redundant(
        C: np.ndarray, lo: np.ndarray, up: np.ndarray, lo_p: np.ndarray, up_p: np.ndarray, n: int
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Replace the sample rows (after the first n, the box rows lo_p <= P <= up_p) that no P in the box
        can violate by empty rows (0 in [-1, 1]): the same feasible set, a much smaller problem for ProxQP
        (most torque and contact rows are far from their bounds within one trust region)."""
        D = C[n:]
        hi = np.maximum(D * lo_p, D * up_p).sum(axis=1)  # max of D P over the box
        low = np.minimum(D * lo_p, D * up_p).sum(axis=1)
        slack = 1e-9 * (1.0 + np.abs(D).sum(axis=1))
        redundant = (low >= lo[n:] + slack) & (hi <= up[n:] - slack)
        if np.any(redundant):
            C = C.copy()
            lo, up = lo.copy(), up.copy()
            idx = n + np.flatnonzero(redundant)
            C[idx] = 0.0
            lo[idx] = -1.0
            up[idx] = 1.0
        return C, lo, up

    def _linear_guess(self, torso: np.ndarray, delta: float = 0.0) -> np.ndarray:
        """P of the first decision from the linearization on the designed orbit (computed once):
        ``min ||J_p p + J_x (torso - S1^f) + J_delta delta||_Q^2 + torque-change penalty`` (p_next = 0),
        with J_delta = d psi+/d(delta) on the designed orbit (the disturbance the decision plans with;
        delta = 0: no such term)."""
        if self._nominal is None:
            g = self.gait
            base = self.family.build(
                0.0, self.t_f, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
            )
            pred = self.predictor.predict(base, self.target, initial_sensitivity=True, include_start=True)
            n = self.family.dimension
            self._nominal = (pred.d_torso_plus[:, :n], pred.d_torso_plus[:, n:], pred.sample_du[:, :, :n])
        J_p, J_x, du = self._nominal
        error = J_x @ (torso - self.target)
        if delta != 0.0:
            error = error + self._nominal_disturbance_jacobian() * delta
        return self._orbit_guess(J_p, du, error)

    def _orbit_guess(self, J_p: np.ndarray, du: np.ndarray, error: np.ndarray) -> np.ndarray:
        """P (the first step's parameters, the rest 0) of ``min ||J_p p + error||_Q^2 + rho ||du p||^2 /
        (K u_max^2) + ||p||_R^2`` within the parameter bounds: the first guesses on the designed orbit's
        linearization (J_p: torso-error Jacobian in p; du: torque sensitivities at the K samples; error: the
        linearized torso error at p = 0, rad and rad/s)."""
        s = self.settings
        n = J_p.shape[1]
        sw = np.sqrt(self._w)
        c = np.sqrt(s.torque_weight / (du.shape[0] * s.u_max**2))
        A = np.vstack([sw[:, None] * J_p, c * du.reshape(-1, n), np.diag(np.sqrt(self._reg[:n] + 1e-12))])
        b = np.concatenate([-sw * error, np.zeros(A.shape[0] - 2)])
        P = np.zeros(self.horizon.dimension)
        P[:n] = np.clip(np.linalg.lstsq(A, b, rcond=None)[0], -self._bound[:n], self._bound[:n])
        return P

    def _state_guess(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``full_state_first_guess``: P of a step's first decision from the linearization of psi+ on the
        designed orbit in the whole post-impact state (computed once): ``min ||J_p p + J_s (S2 - S2*) +
        J_x (S1 - S1^f)||_Q^2 + torque-change penalty + ||p||_R^2``, where J_s is the derivative in the start
        (z2, dz2) of the p = 0 reference (its exact start directions, :meth:`ReferenceFamily.build`)."""
        if self._nominal_state is None:
            g = self.gait
            base = self.family.build(
                0.0, self.t_f, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final,
                start_directions=True,
            )  # fmt: skip
            pred = self.predictor.predict(base, self.target, initial_sensitivity=True, include_start=True)
            n = self.family.dimension
            D = pred.d_torso_plus
            self._nominal_state = (D[:, :n], D[:, n : n + 4], D[:, n + 4 :], pred.sample_du[:, :, :n])
        J_p, J_s, J_x, du = self._nominal_state
        g = self.gait
        ds = np.concatenate([q[:2] - g.q_plus[:2], dq[:2] - g.dq_plus[:2]])
        dx = np.array([q[2], dq[2]]) - self.target
        return self._orbit_guess(J_p, du, J_s @ ds + J_x @ dx)

    def _warm_start(self, base: Reference, first: bool) -> np.ndarray:
        """P of the plan in force, expressed in the new decision's family."""
        h = self.horizon
        P = np.zeros(h.dimension)
        if self._P is None:
            return P
        if first:
            if h.steps == 2:  # the next-step part of the last plan becomes the present step's bumps
                _, p_next = h.split(self._P)
                P[: len(p_next)] = p_next
            return P
        P[: h.n_now] = self.family.represent(self._ref, base)
        P[h.n_now :] = h.split(self._P)[1]
        return P

    def _merit(
        self, plan: HorizonPrediction, P: np.ndarray | None = None, du: np.ndarray | None = None
    ) -> float:
        """The QP objective with the nonlinear torso errors: weighted squared errors over the horizon, plus
        (with P and the torque Jacobian du of the linearization) the torque-change and P penalties."""
        if plan.fell:
            return math.inf
        s = self.settings
        m = plan.torso_plus.shape[0]
        total = 0.0
        if P is not None:
            total += float(np.sum(self._reg * P**2))
            if du is not None and du.shape[0] and self._rho > 0:
                k_s = du.shape[0]
                total += self._rho / (k_s * s.u_max**2) * float(np.sum((du.reshape(-1, P.shape[0]) @ P) ** 2))
        for k in range(m):
            e = plan.torso_plus[k] - self.target
            total += (1.0 if k == m - 1 else self.settings.intermediate_weight) * float(
                np.sum(self._w * e**2)
            )
        look = self._next_step_error(plan)
        if look is not None:
            total += s.next_step_weight * float(np.sum(self._w * look[0] ** 2))
        return total

    def _next_step_error(self, plan: HorizonPrediction) -> tuple[np.ndarray, np.ndarray] | None:
        """``next_step_weight``: (e, de/dP), e = J_x (S1+ - S1^f) + J_s (S2+ - S2*), the linearized torso error
        after the next impact under the next step's p = 0 reference (rad, rad/s); None when off."""
        if self.settings.next_step_weight <= 0 or plan.fell:
            return None
        one = plan.steps[0]
        if one.impact is None:
            return None
        if self._nominal_state is None:
            self._state_guess(self.gait.q_plus, self.gait.dq_plus)  # computes the derivatives once
        _, J_s, J_x, _ = self._nominal_state
        g = self.gait
        qp, dqp = one.impact.q_plus, one.impact.dq_plus
        ds = np.concatenate([qp[:2] - g.q_plus[:2], dqp[:2] - g.dq_plus[:2]])
        dx = np.array([qp[2], dqp[2]]) - self.target
        e = J_s @ ds + J_x @ dx
        n = plan.jacobians.shape[2]
        D = one.d_post[:, :n]
        de = J_s @ D[[0, 1, 3, 4]] + J_x @ D[[2, 5]]
        return e, de

    def _next_step_rows(
        self, plan: HorizonPrediction, P: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The Gauss-Newton rows (A, b, weights) of the ``next_step_weight`` term around P."""
        look = self._next_step_error(plan)
        if look is None:
            return None
        e, de = look
        return de, de @ P - e, self._w * self.settings.next_step_weight

    def _gauss_newton(
        self,
        base: Reference,
        P: np.ndarray,
        cur: HorizonPrediction,
        torso: np.ndarray,
        first: bool,
        mode: int,
        max_it: int,
    ) -> tuple[np.ndarray, HorizonPrediction, list, int, str, bool]:
        """Gauss-Newton with a trust region and a backtracking line search on the merit.

        Returns (P, prediction, iterates, QP solves, last status, a QP failed).
        """
        s = self.settings
        iterates = [(P, cur)]
        iterations, status = 0, "converged"
        while iterations < max_it and not cur.fell and self._error(cur) > s.tolerance:
            iterations += 1
            C, lo, up = self._constraint_rows(cur, P, freeze_end=mode != s.horizon)
            A, b, wts = self._objective(cur, P)
            res = self.qp.solve(A, b, wts, self._reg, C, lo, up)
            status = res.status
            if not res.ok:
                return P, cur, iterates, iterations, status, True
            step = res.x - P
            accepted = None
            du = cur.sample_du
            m_cur = self._merit(cur, P, du)
            for alpha in (1.0, 0.5, 0.25):
                trial = self.horizon.predict(
                    base, P + alpha * step, torso, first, steps=mode, disturbance=self.disturbance
                )
                better = self._merit(trial, P + alpha * step, du) < m_cur
                if not trial.fell and (better or (self._feasible(trial) and not self._feasible(cur))):
                    accepted = (P + alpha * step, trial)
                    break
            if accepted is None:
                status = "converged (line search)"
                break
            moved = float(np.max(np.abs(accepted[0] - P)))
            e_old = self._error(cur)
            m_new = self._merit(accepted[1], accepted[0], du)
            P, cur = accepted
            iterates.append((P, cur))
            if moved < 1e-10 or abs(e_old - self._error(cur)) < 1e-3 * e_old or m_cur - m_new < 1e-3 * m_cur:
                # converged: the step no longer moves P, the torso error, or the regularized objective
                # (near the regularized optimum the torque-change penalty, not the error, decides)
                break
        return P, cur, iterates, iterations, status, False

    def _decide(self, t: float, q: np.ndarray, dq: np.ndarray, first: bool) -> None:
        s = self.settings
        wall0 = time.perf_counter()
        eta = self._t_k + self.t_f - t
        if eta <= 1e-9:
            return  # past the planned impact: keep extrapolating the plan in force
        mid = s.midstep_torque_weight
        self._rho = s.torque_weight if first or mid is None else mid
        a0 = None if first or self._ref is None else self._ref.evaluate(t)[2]
        base = self.family.build(t, eta, q[:2], dq[:2], a0, self.gait.z2_final, self.gait.dz2_final)
        previous = None if first or self._plan is None else (self._P, self._plan)
        P = self._warm_start(base, first)
        torso = np.array([q[2], dq[2]])
        if s.estimate_torso_mass:
            self._estimate_torso_mass(t, torso, first)
        if s.disturbance_observer:
            self._observe(t, torso, first)
        delta = self.disturbance
        max_it = s.first_iterations if first else s.iterations
        cur = self.horizon.predict(base, P, torso, first, disturbance=delta)
        err0 = self._error(cur)
        iterations = 0
        if first and s.best_first_start:
            P, cur = self._best_first_start(base, P, cur, torso, delta)
        if cur.fell and delta != 0.0:
            P, cur, iterations = self._continuation(base, P, torso, first, max_it, delta)
        if cur.fell and first:
            # Even the first guess falls (no gradient to follow): start from the linearization of psi+ on
            # the designed orbit (with best_first_start including delta), scaled down until it stands.
            if s.full_state_first_guess:
                guess = self._state_guess(q, dq)
            else:
                guess = self._linear_guess(torso, delta if s.best_first_start else 0.0)
            for scale in (1.0, 0.5, 0.25, 0.125):
                trial = self.horizon.predict(base, scale * guess, torso, first, steps=1, disturbance=delta)
                if not trial.fell:
                    P = scale * guess
                    cur = self.horizon.predict(base, P, torso, first, disturbance=delta)
                    break
        if cur.fell and s.horizon == 2:
            # The uncorrected next step falls: plan one step ahead first (end parameters frozen), then
            # look two steps ahead from there.
            one = self.horizon.predict(base, P, torso, first, steps=1, disturbance=delta)
            P, _, _, it1, _, _ = self._gauss_newton(base, P, one, torso, first, 1, max_it)
            iterations += it1
            cur = self.horizon.predict(base, P, torso, first, disturbance=delta)
        P, cur, iterates, it2, status, failed = self._gauss_newton(
            base, P, cur, torso, first, s.horizon, max_it
        )
        iterations += it2
        if self._feasible(cur) and not failed:
            chosen = (P, cur)
        else:
            failed = True
            feasible = [it for it in iterates if self._feasible(it[1])]
            if feasible:
                chosen = min(feasible, key=lambda it: self._error(it[1]))
                status += " (kept best physical iterate)"
            elif previous is not None and self._feasible(previous[1]):
                chosen = previous
                status += " (kept previous plan)"
            else:
                # nothing physical: the least violating candidate (the plan in force counts as one)
                candidates = iterates + ([previous] if previous is not None else [])
                chosen = min(candidates, key=lambda it: (self._violation(it[1]), self._merit(it[1])))
                status += " (no physical plan)"
        self._P, self._plan = chosen
        self._ref = chosen[1].references[0]
        self._planned_from = (self._step, t, torso.copy())
        if s.disturbance_observer:
            self._observation = (self._step, t, torso.copy(), delta, self._ref)
        if s.estimate_torso_mass:
            self._mass_observation = (self._step, t, torso.copy(), self.torso_mass, delta, self._ref)
        plan = chosen[1]
        peak = float(np.max(np.abs(plan.sample_u))) if plan.sample_u.size else math.nan
        self.decisions.append(
            DecisionRecord(
                step=self._step,
                index=self._i,
                t=t,
                eta=eta,
                iterations=iterations,
                failed=failed,
                status=status,
                predicted_error=self._error(plan),
                initial_error=err0,
                next_impact_error=self._error(plan, 0),
                p=chosen[0].copy(),
                peak_torque=peak,
                wall_time=time.perf_counter() - wall0,
                disturbance=delta,
                torso_mass=self.torso_mass,
            )
        )

    def _continuation(
        self, base: Reference, P: np.ndarray, torso: np.ndarray, first: bool, max_it: int, delta: float
    ) -> tuple[np.ndarray, HorizonPrediction, int]:
        """Continuation in the disturbance when the starting plan is predicted to fall under delta (no
        gradient to follow): Gauss-Newton under the largest fraction of delta (of 1/2, 1/4, 1/8, 0) under
        which the plan stands, then under growing fractions up to delta, each from the previous plan.
        Returns (P, its prediction under delta, QP solves); if even the last plan falls under delta, the
        last plan that stands and its prediction under the fraction it stands under (the best the family
        can do: it is then planned against part of the estimated disturbance only)."""
        s = self.settings
        keep = self.disturbance
        start = None
        for f in (0.5, 0.25, 0.125, 0.0):
            if not self.horizon.predict(base, P, torso, first, disturbance=f * delta).fell:
                start = f
                break
        iterations = 0
        standing = None  # the plan under the largest fraction of delta it stands under
        if start is not None:
            try:
                for f in [start] + [start + (1.0 - start) * k / 4 for k in (1, 2, 3)]:
                    self.disturbance = f * delta
                    cur = self.horizon.predict(base, P, torso, first, disturbance=f * delta)
                    if cur.fell:
                        break
                    P, cur, _, it, _, _ = self._gauss_newton(base, P, cur, torso, first, s.horizon, max_it)
                    iterations += it
                    standing = (P, cur)
            finally:
                self.disturbance = keep
        full = self.horizon.predict(base, P, torso, first, disturbance=delta)
        if full.fell and standing is not None:
            return standing[0], standing[1], iterations
        return P, full, iterations

    # ------------------------------------------------------------------ slope (notes/slope.md)
    def _nominal_disturbance_jacobian(self) -> np.ndarray:
        """d psi+/d(delta) (rad/(N m), rad/(s N m)) of the p = 0 plan from the designed orbit's post-impact
        state (computed once)."""
        if self._nominal_delta is None:
            g = self.gait
            base = self.family.build(
                0.0, self.t_f, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
            )
            pred = self.predictor.predict(
                base, self.target, sensitivity=False, include_start=True, disturbance_sensitivity=True
            )
            self._nominal_delta = pred.d_torso_plus[:, 0].copy()
        return self._nominal_delta

    def _best_first_start(
        self, base: Reference, P: np.ndarray, cur: HorizonPrediction, torso: np.ndarray, delta: float
    ) -> tuple[np.ndarray, HorizonPrediction]:
        """``best_first_start``: (P, prediction) of the standing candidate with the smallest torso error among
        the warm start (P, cur) and P + s g, s = 1, 1/2, 1/4, with g the disturbance part of the linear guess
        (the designed orbit's plan shifted for delta, :meth:`_linear_guess` at S1 = S1^f); (P, cur) if none
        stands or delta = 0."""
        if delta == 0.0:
            return P, cur
        candidates = [(P, cur)]
        guess = self._linear_guess(self.target, delta)
        for scale in (1.0, 0.5, 0.25):
            Pc = P + scale * guess
            pred = self.horizon.predict(base, Pc, torso, True, disturbance=delta)
            if not pred.fell:
                candidates.append((Pc, pred))
        return min(candidates, key=lambda c: self._merit(c[1]))

    def _sample_forces(self, plan: HorizonPrediction) -> np.ndarray:
        """(k, 2) stance-foot reaction (F_x, F_y) at the plan's samples (N); with ``slope_forces`` and
        delta != 0, F_x less the slope's gravity component delta / y_c (see :class:`RHCSettings`)."""
        F = plan.sample_force
        delta = self.disturbance
        if not (self.settings.slope_forces and delta != 0.0 and F.shape[0]):
            return F
        p = self.walker.params
        c = np.cos(plan.sample_q)
        y_c = (
            p.m * 0.5 * p.r * c[:, 0]
            + p.MH * p.r * c[:, 0]
            + p.m * (p.r * c[:, 0] - 0.5 * p.r * c[:, 1])
            + p.MT * (p.r * c[:, 0] + p.l * c[:, 2])
        ) / p.total_mass
        out = F.copy()
        out[:, 0] -= delta / y_c
        return out

    def _median_step(self, d_prev: float, raw: float) -> float:
        """``disturbance_median``: the change of delta toward the median of this interval's own estimate
        ``raw``, the previous interval's (delta itself before there is one) and ``d_prev`` (N m)."""
        last = self._raw_disturbance
        self._raw_disturbance = raw
        ref = d_prev if last is None else last
        return float(np.median([raw, ref, d_prev])) - d_prev

    def _observe(self, t: float, torso: np.ndarray, first: bool) -> None:
        """Update the disturbance estimate (``disturbance_observer``) from the measured torso state at t.

        The plan in force was decided at the previous decision t_prev of this step from the measured
        torso x_prev with delta_prev; its torso prediction for now, x(t; delta) (perfect tracking of its leg
        reference, :meth:`lcw.prediction.Predictor.torso_at`), is compared with the measurement x_m, and
        ``delta = delta_prev - gain (J^T W r) / (J^T W J)`` with r = x(t; delta_prev) - x_m, J = dx/d(delta),
        W = diag(weights), the change limited to ``disturbance_rate`` and delta to ``disturbance_bound``. The first decision of a step (just after an
        impact, which the controller does not see coming) keeps delta.
        """
        obs = self._observation
        if first or obs is None or obs[0] != self._step:
            return
        _, t_prev, x_prev, d_prev, ref = obs
        out = self.predictor.torso_at(ref, x_prev, t_prev, t, d_prev)
        if out is None:
            return
        x_pred, J = out
        w = self._w
        den = float(J @ (w * J))
        if not (den > 0.0 and math.isfinite(den)):
            return
        s = self.settings
        step = s.observer_gain * (-float(J @ (w * (x_pred - torso))) / den)
        if s.disturbance_median:
            step = self._median_step(d_prev, d_prev + step)
        step = min(max(step, -s.disturbance_rate), s.disturbance_rate)
        self.disturbance = float(np.clip(d_prev + step, -s.disturbance_bound, s.disturbance_bound))

    # ------------------------------------------------------------------ adaptive torso mass
    def _init_torso_mass_estimate(self) -> None:
        """Set up ``estimate_torso_mass``: the compiled backend's point-mass model is the one adapted."""
        if self.predictor.backend != "compiled":
            raise ControllerError(
                "RHCSettings.estimate_torso_mass needs the compiled prediction backend, but the predictor "
                f"uses {self.predictor.backend!r}: {self.predictor.backend_reason}"
            )
        self._mass_predictor = self.predictor  # the model's point masses
        self._mass_predictors: dict[float, Predictor] = {}
        self._mass_information = 0.0  # accumulated J^T W J (rad^2/kg^2 weighted)
        # the first guess of a step (linearization on the designed orbit) stays on the model the gait was
        # designed for: under another torso mass the designed orbit's prediction may fall
        self._linear_guess(self.target)

    def _predictor_for(self, mass: float) -> Predictor:
        """The predictor on the controller's point-mass model with the torso mass ``mass`` (kg)."""
        pred = self._mass_predictors.get(mass)
        if pred is None:
            if len(self._mass_predictors) > 64:
                self._mass_predictors.clear()
            pm = self._mass_predictor._pm
            masses = pm.mass.copy()
            masses[3] = mass  # (stance leg, hip, swing leg, torso): lcw.compiled.three_link
            pred = self._mass_predictor.with_point_masses(dataclasses.replace(pm, mass=masses))
            self._mass_predictors[mass] = pred
        return pred

    def _estimate_torso_mass(self, t: float, torso: np.ndarray, first: bool) -> None:
        """Update the torso-mass estimate (``estimate_torso_mass``) from the measured torso state at t and
        make the predictions use it.

        With the previous decision's measured torso x_prev at t_prev, its MT estimate m, delta and its
        reference: x(m) = the torso at t under perfect tracking (:meth:`lcw.prediction.Predictor.torso_at`),
        J = (x(m + h) - x(m - h)) / (2 h), r = x(m) - x_m, ``I <- lambda I + J^T W J`` (lambda =
        ``torso_mass_memory``) and ``m <- m - gain (J^T W r) / I``, the change limited to
        ``torso_mass_rate``, m to ``torso_mass_bounds`` times the model's MT; an interval whose own step
        ``|J^T W r| / (J^T W J)`` exceeds ``torso_mass_gate`` is skipped. The first
        decision of a step (after an impact the controller does not see coming) keeps m.
        """
        s = self.settings
        obs = self._mass_observation
        if not first and obs is not None and obs[0] == self._step:
            _, t_prev, x_prev, m_prev, d_prev, ref = obs
            h = s.torso_mass_fd_step
            outs = [
                self._predictor_for(m).torso_at(ref, x_prev, t_prev, t, d_prev)
                for m in (m_prev, m_prev + h, m_prev - h)
            ]
            if all(o is not None for o in outs):
                x0, xp, xm = (o[0] for o in outs)
                J = (xp - xm) / (2.0 * h)
                w = self._w
                info = float(J @ (w * J))
                den = s.torso_mass_memory * self._mass_information + info
                g = float(J @ (w * (x0 - torso)))
                if den > 0.0 and math.isfinite(den) and abs(g) <= s.torso_mass_gate * info:
                    self._mass_information = den
                    step = s.torso_mass_gain * (-g / den)
                    step = min(max(step, -s.torso_mass_rate), s.torso_mass_rate)
                    m0 = float(self.walker.params.MT)
                    lo, hi = s.torso_mass_bounds
                    self.torso_mass = float(np.clip(m_prev + step, lo * m0, hi * m0))
        self.predictor = self._predictor_for(self.torso_mass)
        self.horizon.predictor = self.predictor

    def _tracking_model(self) -> object:
        """The point-mass model of the computed-torque law: the estimated one with ``adapt_tracking``."""
        return self.predictor._pm if self.settings.adapt_tracking else self._law_model

    def _adapted_torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """``adapt_tracking``: the torque (N m) of :meth:`compiled_law` at (t, q, dq), evaluated by the
        compiled closed loop (:func:`lcw.fast_hybrid.closed_loop`; the torque depends only on the law's
        model, the plant's entry is the same model)."""
        from lcw.fast_hybrid import closed_loop, model_args

        # the law changes only at decisions: keep it while the reference in force and the estimate are the same
        # (the cache holds the reference itself, so its identity cannot be reused by a new one)
        cached = getattr(self, "_adapted_law", None)
        key = (self._ref, self.torso_mass)
        if cached is None or cached[0][0] is not key[0] or cached[0][1] != key[1]:
            law = self.compiled_law(t)
            if law is None:
                raise ControllerError("RHCSettings.adapt_tracking needs the plain tracker (no compiled law)")
            cached = (key, model_args(law.model), *law.kernel_args())
            self._adapted_law = cached
        _, plant, cm, la = cached
        x = np.concatenate([np.asarray(q, float), np.asarray(dq, float)])
        return closed_loop(plant, cm, la, float(t), x)[1]
