"""The hybrid walking system: continuous dynamics, guard, reset map, and a validated simulator.

Hybrid parts (state layout in :mod:`lcw.model`):

- continuous dynamics: single support, eq. (1), stance foot pinned, ``ddq = M^-1 (S u - N - G)``;
- guard: the swing foot reaches the ground moving downward, ahead of the stance foot. For |q| < pi/2
  the swing foot height ``r (cos q1 - cos q2)`` vanishes ahead of the stance foot (q1 > q2) exactly
  when ``q1 + q2 = 0``, and it moves down exactly when ``q1 + q2`` increases; the guard function is
  therefore ``q1 + q2`` crossing zero upward with ``q1 > q2``. The swing foot also passes through the
  ground level near mid-stance (rigid legs would scuff); the telescopic swing leg retracts there, which
  is the paper's telescopic-leg assumption, so that crossing is not an impact;
- reset map: the impact of eq. (7) and the relabeling of eq. (8) (:meth:`lcw.model.Walker.impact`).

The simulator integrates the continuous dynamics with SciPy's DOP853 (default relative and absolute
tolerance 1e-10), one segment between two controller decision instants at a time, so that a controller
whose law changes at decision instants (the RHC of section 5) is integrated exactly. A controller whose law
between two decisions is the plain computed-torque tracking of a polynomial reference can hand it over
(``compiled_law``, :class:`CompiledLawController`); on a point-mass plant the segment is then integrated
in one compiled call (:mod:`lcw.fast_hybrid`: Dormand-Prince 5(4) as accurate as DOP853 at the same
tolerances, the same events and samples, some 100x faster). :attr:`SimulationOptions.integrator` chooses.
Either way the bookkeeping (decisions, pushes, impacts, step records, contact checks) is the same code.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np
from scipy.integrate import solve_ivp

from lcw.errors import ControllerError, ModelError
from lcw.impact import ImpactResult
from lcw.model import Walker

if TYPE_CHECKING:
    from lcw.compiled import PointMassModel
    from lcw.fast_hybrid import HZDLaw, TrackingLaw

    CompiledLaw = TrackingLaw | HZDLaw


class Controller(Protocol):
    """What the simulator asks of a controller.

    ``torque`` must be a function of (t, q, dq) alone between two calls of ``update``/``start_step``.
    A controller may also offer ``compiled_law`` (:class:`CompiledLawController`).
    """

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Called at the start of every step (t = 0 and just after each impact, relabeled state)."""

    def next_update(self, t: float) -> float | None:
        """Absolute time of the next decision instant strictly after t, or None."""

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Called at each decision instant returned by :meth:`next_update`."""

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u = (u1, u2) in N m."""


class CompiledLawController(Controller, Protocol):
    """A controller that can hand its law over to the compiled integrator (:mod:`lcw.fast_hybrid`)."""

    def compiled_law(self, t: float) -> CompiledLaw | None:
        """The law ``torque`` follows from t (just after ``start_step``/``update``) until the next decision
        instant, as a :mod:`lcw.fast_hybrid` law (:class:`~lcw.fast_hybrid.TrackingLaw` for the RHC's
        tracking, :class:`~lcw.fast_hybrid.HZDLaw` for the HZD baseline); None if it is not one (the simulator then calls
        ``torque`` through SciPy for this segment)."""


INTEGRATORS = ("auto", "scipy", "compiled")
"""Values of :attr:`SimulationOptions.integrator`."""


class FunctionController:
    """A controller given by a plain callback ``u(t, q, dq)`` (no decision instants).

    ``t`` is the time since the start of the current step (s).
    """

    def __init__(self, fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray]) -> None:
        self.fn = fn
        self._t0 = 0.0

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        self._t0 = t

    def next_update(self, t: float) -> float | None:  # noqa: D102
        return None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        pass

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:  # noqa: D102
        return np.asarray(self.fn(t - self._t0, q, dq), dtype=float)


def passive() -> FunctionController:
    """The zero-torque controller u = 0."""
    return FunctionController(lambda t, q, dq: np.zeros(2))


@dataclass(frozen=True)
class VelocityJump:
    """An instantaneous change of the generalized velocity during single support (e.g. a push).

    Attributes:
        step: index of the step during which it acts (0 for the first).
        time: time after that step's start (s), > 0; it does not act if the step has ended before.
        apply: ``(q, dq) -> dq_new`` (rad, rad/s); the configuration does not change.
    """

    step: int
    time: float
    apply: Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True)
class SimulationOptions:
    """Settings of :func:`simulate`.

    Attributes:
        rtol, atol: DOP853 tolerances (relative; absolute in rad and rad/s).
        sample_dt: spacing (s) of the recorded trajectory, also where contact forces are checked.
        max_step_time: a step with no impact after this long (s) ends the run as "no_impact".
        mu: friction coefficient of the ground (stance and impulse), default 0.8.
        min_hip_height: the run ends as "fell" when the hip drops below this height (m).
        check_contact: end the run when the normal force is < 0 ("lifted_off") or |F_t/F_n| > mu
            ("slipped"), and when the trailing foot does not lift off at impact ("no_liftoff").
        jumps: velocity jumps (pushes) applied at given times of given steps; default none. The
            integration stops at each, the velocity is replaced, and the controller is not called (it
            sees the new state through ``torque`` and at its next decision instant).
        integrator: "scipy": every segment by SciPy's DOP853 on the controller's ``torque`` and the
            Pinocchio model; "compiled": every segment by :mod:`lcw.fast_hybrid` (the controller must
            give a ``compiled_law`` for every segment and the plant must be the point-mass walker of
            :func:`lcw.compiled.compiled_model`, else :class:`lcw.errors.ControllerError` /
            :class:`lcw.errors.ModelError`); "auto" (default): compiled for the segments whose law the
            controller gives, when the plant is a point-mass walker, SciPy otherwise. Both take ``rtol`` and
            ``atol`` (the compiled path holds its local error to :data:`lcw.fast_hybrid.ACCURACY_FACTOR`
            times them, which makes the two about equally accurate) and have the same events and samples.
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    sample_dt: float = 0.002
    max_step_time: float = 3.0
    mu: float = 0.8
    min_hip_height: float = 0.5
    check_contact: bool = True
    jumps: tuple[VelocityJump, ...] = ()
    integrator: str = "auto"

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(
                f"SimulationOptions.integrator must be one of {', '.join(INTEGRATORS)}, got {self.integrator!r}"
            )
        checks = {
            "rtol": self.rtol > 0,
            "atol": self.atol > 0,
            "sample_dt": self.sample_dt > 0,
            "max_step_time": self.max_step_time > 0,
            "mu": self.mu >= 0,
            "min_hip_height": self.min_hip_height >= 0,
        }
        for name, ok in checks.items():
            if not ok or not math.isfinite(getattr(self, name)):
                raise ValueError(
                    f"SimulationOptions.{name} must be a positive finite number, got {getattr(self, name)}"
                )


@dataclass(frozen=True)
class StepRecord:
    """One step of the walk, from the start of a single-support phase to the impact that ends it.

    Attributes:
        index: step number, 0 for the first.
        t_start: time of the step's start (s); duration: its length (s).
        q_start, dq_start: state at the start (post-impact of the previous step, relabeled).
        q_pre, dq_pre: state just before the impact that ends the step (rad, rad/s).
        q_post, dq_post: state just after it, relabeled (eq. 8).
        impulse: (F_x, F_y) ground impulse on the landing foot (N s).
        impulse_friction_ratio: |F_x / F_y| of the impulse.
        trailing_foot_velocity: (vx, vy) of the trailing foot just after impact (m/s); vy > 0 lifts off.
        min_normal_force: smallest stance normal force F_y over the step's samples (N).
        max_friction_ratio: largest |F_x / F_y| over the step's samples.
        max_abs_torque: largest (|u1|, |u2|) over the step's samples (N m).
        stance_foot_x: world x of the stance foot during the step (m).
        step_length: distance from the stance foot to the landing foot (m).
    """

    index: int
    t_start: float
    duration: float
    q_start: np.ndarray
    dq_start: np.ndarray
    q_pre: np.ndarray
    dq_pre: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    impulse: np.ndarray
    impulse_friction_ratio: float
    trailing_foot_velocity: np.ndarray
    min_normal_force: float
    max_friction_ratio: float
    max_abs_torque: np.ndarray
    stance_foot_x: float
    step_length: float


@dataclass
class Trajectory:
    """The sampled run; row i is at time t[i]. Physical leg A is the stance leg on even steps.

    Attributes: t (s), q (rad), dq (rad/s), u (N m), force (F_x, F_y on the stance foot, N),
    step (index of the step), stance_foot_x (world x of the stance foot, m).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    force: np.ndarray
    step: np.ndarray
    stance_foot_x: np.ndarray


@dataclass
class SimulationResult:
    """Outcome of :func:`simulate`.

    ``status`` is "walking" when all requested steps were taken, else one of "fell", "no_impact",
    "lifted_off", "slipped", "no_liftoff", "diverged"; ``message`` says what happened, with numbers.
    ``stats``: "scipy_segments", "compiled_segments" (segments integrated by each path),
    "rhs_evaluations" and "integration_steps" (right-hand side evaluations and accepted steps of both).
    """

    status: str
    message: str
    steps: list[StepRecord]
    trajectory: Trajectory
    impacts: list[ImpactResult] = field(default_factory=list)
    stats: dict[str, int] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True if the walker took every requested step."""
        return self.status == "walking"

    @property
    def distance(self) -> float:
        """Distance walked (m): world x of the last landing foot minus the first stance foot."""
        if not self.steps:
            return 0.0
        return self.steps[-1].stance_foot_x + self.steps[-1].step_length - self.steps[0].stance_foot_x

    @property
    def duration(self) -> float:
        """Simulated time (s) up to the last impact."""
        return sum(s.duration for s in self.steps)

    @property
    def average_speed(self) -> float:
        """Distance / simulated time (m/s) over the completed steps."""
        return self.distance / self.duration if self.steps else 0.0


def guard(q: np.ndarray) -> float:
    """Guard function q1 + q2: the impact is its upward zero crossing with q1 > q2 (see module doc)."""
    return float(q[0] + q[1])


def is_impact(q: np.ndarray, dq: np.ndarray) -> bool:
    """True if (q, dq) is on the guard from the right side: swing foot ahead and moving down."""
    return bool(q[0] > q[1] and dq[0] + dq[1] > 0.0)


class _Recorder:
    """The sampled trajectory, kept as one chunk of rows per segment."""

    def __init__(self) -> None:
        self.chunks: list[tuple[np.ndarray, ...]] = []
        self._last: tuple[int, float] = (-1, -math.inf)

    def extend(
        self, t: np.ndarray, x: np.ndarray, u: np.ndarray, f: np.ndarray, step: int, xf: float
    ) -> None:
        """Rows at the times t (n,) with states x (n, 6), torques u (n, 2), forces f (n, 2)."""
        n = t.shape[0]
        if n:
            self.chunks.append(
                (t, x[:, :3], x[:, 3:], u, f, np.full(n, step, dtype=int), np.full(n, float(xf)))
            )
            self._last = (step, float(t[-1]))

    def last_time(self, step: int) -> float:
        """Time of the last row of step ``step`` (-inf if it has none yet)."""
        return self._last[1] if self._last[0] == step else -math.inf

    def trajectory(self) -> Trajectory:
        if not self.chunks:
            return Trajectory(
                np.zeros(0), np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 2)), np.zeros((0, 2)),
                np.zeros(0, dtype=int), np.zeros(0),
            )  # fmt: skip
        cols = [np.concatenate([c[i] for c in self.chunks]) for i in range(7)]
        return Trajectory(*(np.array(c, dtype=int if i == 5 else float) for i, c in enumerate(cols)))


@dataclass
class _Segment:
    """One integrated segment: where it ended (s), the state there, what ended it (None, "impact", "hip",
    "torso"), its samples (times s, states, u N m, forces N; the last at t), and the integrator's counts.
    ``error`` is set (and ``t`` is where it happened) if the integration failed."""

    t: float
    x: np.ndarray
    ended_by: str | None
    sample_t: np.ndarray
    sample_x: np.ndarray
    sample_u: np.ndarray
    sample_force: np.ndarray
    evaluations: int = 0
    steps: int = 0
    error: str | None = None


def _sample_times(next_sample: float, seg_end: float, dt: float, last: float) -> np.ndarray:
    """The grid ``next_sample + j dt`` after ``last`` and before ``seg_end`` (1e-12 s margins), then seg_end."""
    grid = np.arange(next_sample, seg_end, dt)
    grid = grid[(grid > last + 1e-12) & (grid < seg_end - 1e-12)]
    return np.append(grid, seg_end)


def _failed(t: float, x: np.ndarray, message: str) -> _Segment:
    empty = np.zeros((0, 2))
    return _Segment(t, x, None, np.zeros(0), np.zeros((0, 6)), empty, empty, error=message)


def _segment_scipy(
    walker: Walker,
    controller: Controller,
    t: float,
    t_end: float,
    x: np.ndarray,
    opts: SimulationOptions,
    t_start: float,
    next_sample: float,
    last: float,
) -> _Segment:
    """Integrate [t, t_end] by SciPy's DOP853 on ``controller.torque`` and the Pinocchio model, up to the
    first event: the guard (after ``t_start + 1e-6`` with q1 > q2), the hip below ``opts.min_hip_height``,
    the torso below the hip."""
    r = walker.params.r

    def rhs(t_: float, x_: np.ndarray) -> np.ndarray:
        u = controller.torque(t_, x_[:3], x_[3:])
        return np.concatenate([x_[3:], walker.forward_dynamics(x_[:3], x_[3:], u)])

    def ev_guard(t_: float, x_: np.ndarray) -> float:
        return x_[0] + x_[1]

    ev_guard.direction = 1.0  # type: ignore[attr-defined]

    def ev_hip(t_: float, x_: np.ndarray) -> float:
        return r * math.cos(x_[0]) - opts.min_hip_height

    ev_hip.terminal = True  # type: ignore[attr-defined]
    ev_hip.direction = -1.0  # type: ignore[attr-defined]

    def ev_torso(t_: float, x_: np.ndarray) -> float:
        return math.cos(x_[2])

    ev_torso.terminal = True  # type: ignore[attr-defined]
    ev_torso.direction = -1.0  # type: ignore[attr-defined]

    try:
        sol = solve_ivp(
            rhs,
            (t, t_end),
            x,
            method="DOP853",
            rtol=opts.rtol,
            atol=opts.atol,
            events=(ev_guard, ev_hip, ev_torso),
            dense_output=True,
        )
    except (FloatingPointError, np.linalg.LinAlgError, ValueError) as exc:
        return _failed(t, x, str(exc))
    seg_end = sol.t[-1]
    ended_by = None
    impact_state = None
    for te, ye in zip(sol.t_events[0], sol.y_events[0], strict=True):
        if te > t_start + 1e-6 and ye[0] > ye[1]:
            seg_end, ended_by, impact_state = te, "impact", ye
            break
    for name, idx in (("hip", 1), ("torso", 2)):
        if len(sol.t_events[idx]) and sol.t_events[idx][0] <= seg_end:
            seg_end, ended_by = sol.t_events[idx][0], name
    # A failure of the integrator (or a non-finite state) counts only if it comes before the event
    # that ends the segment: past an impact the continuous dynamics no longer apply.
    reached = sol.t <= seg_end
    if (sol.status == -1 and ended_by is None) or not np.all(np.isfinite(sol.y[:, reached])):
        return _failed(sol.t[-1], x, sol.message)
    times = _sample_times(next_sample, seg_end, opts.sample_dt, last)
    xs = sol.sol(times).T
    # A touchdown that dips below the ground and back within one DOP853 step (a grazing foot) shows no
    # sign change at the step ends; the samples (every sample_dt) see it: locate it on the dense output.
    graze = _grazing_touchdown(sol.sol, t, x, times, xs, t_start)
    if graze is not None:
        seg_end, ended_by, impact_state = graze, "impact", sol.sol(graze)
        times = _sample_times(next_sample, seg_end, opts.sample_dt, last)
        xs = sol.sol(times).T
    us = np.zeros((times.shape[0], 2))
    fs = np.zeros((times.shape[0], 2))
    for i, ts in enumerate(times):
        us[i] = controller.torque(ts, xs[i, :3], xs[i, 3:])
        ddq = walker.forward_dynamics(xs[i, :3], xs[i, 3:], us[i])
        f = walker.contact_force_from_acceleration(xs[i, :3], xs[i, 3:], ddq)
        fs[i] = (f.Fx, f.Fy)
    x_end = impact_state if ended_by == "impact" else sol.sol(seg_end)
    return _Segment(seg_end, x_end, ended_by, times, xs, us, fs, sol.nfev, len(sol.t) - 1)


def _grazing_touchdown(
    dense: Callable[[float], np.ndarray],
    t: float,
    x: np.ndarray,
    times: np.ndarray,
    xs: np.ndarray,
    t_start: float,
) -> float | None:
    """The first upward guard crossing (q1 + q2 through 0 with q1 > q2, after t_start + 1e-6 s) between
    consecutive samples (the segment start (t, x), then ``times``/``xs``), located by Brent's method on the
    dense output; None if the samples show none."""
    from scipy.optimize import brentq

    g = np.concatenate([[x[0] + x[1]], xs[:, 0] + xs[:, 1]])
    tt = np.concatenate([[t], times])
    ahead = np.concatenate([[x[0] > x[1]], xs[:, 0] > xs[:, 1]])
    up = np.flatnonzero((g[:-1] < 0.0) & (g[1:] > 0.0) & ahead[1:] & (tt[1:] > t_start + 1e-6))
    if not up.size:
        return None
    i = int(up[0])

    def guard_at(s: float) -> float:
        y = dense(s)
        return float(y[0] + y[1])

    return float(brentq(guard_at, tt[i], tt[i + 1], xtol=1e-14, rtol=4 * np.finfo(float).eps))


def _segment_compiled(
    plant: PointMassModel,
    law: CompiledLaw,
    r: float,
    t: float,
    t_end: float,
    x: np.ndarray,
    opts: SimulationOptions,
    t_start: float,
    next_sample: float,
    last: float,
    first_step: float,
) -> tuple[_Segment, float]:
    """The same as :func:`_segment_scipy` for the closed loop ``plant`` + ``law``, in one compiled call
    (:func:`lcw.fast_hybrid.integrate_segment`); also returns the step size to try next (s)."""
    from lcw.fast_hybrid import integrate_segment

    res = integrate_segment(
        plant, law, t, t_end, x, rtol=opts.rtol, atol=opts.atol, step_start=t_start,
        min_hip_height=opts.min_hip_height, hip_radius=r, sample_start=next_sample,
        sample_dt=opts.sample_dt, last_sample=last, first_step=first_step,
    )  # fmt: skip
    if not res.ok:
        return _failed(res.t, x, "required step size is less than the spacing of numbers"), 0.0
    seg = _Segment(
        res.t, res.x, res.ended_by, res.sample_t, res.sample_x, res.sample_u, res.sample_force,
        res.evaluations, res.accepted,
    )  # fmt: skip
    return seg, res.next_step


def _compiled_path(
    walker: Walker, controller: Controller, opts: SimulationOptions
) -> tuple[PointMassModel | None, Callable[[float], CompiledLaw | None] | None]:
    """(plant point-mass model, ``controller.compiled_law``) if the compiled integrator may be used, else
    (None, None); with ``integrator="compiled"`` an error says why it may not."""
    if opts.integrator == "scipy":
        return None, None
    law_of = getattr(controller, "compiled_law", None)
    if not callable(law_of):
        if opts.integrator == "compiled":
            raise ControllerError(
                f"integrator='compiled' needs a controller with compiled_law(t) (lcw.hybrid.CompiledLawController); "
                f"{type(controller).__name__} has none: use integrator='auto' or 'scipy'"
            )
        return None, None
    from lcw.compiled import compiled_model

    plant, reason = compiled_model(walker)
    if plant is None:
        if opts.integrator == "compiled":
            raise ModelError(f"integrator='compiled' needs a point-mass plant: {reason}")
        return None, None
    return plant, law_of


def simulate(
    walker: Walker,
    controller: Controller,
    q0: Sequence[float],
    dq0: Sequence[float],
    steps: int,
    options: SimulationOptions | None = None,
    on_step: Callable[[StepRecord], None] | None = None,
) -> SimulationResult:
    """Simulate ``steps`` steps of the hybrid walker from the single-support state (q0, dq0).

    Each step: integrate eq. (1) under ``controller`` until the guard (see :func:`guard`), apply the
    impact map of eqs. (7)-(10), record a :class:`StepRecord` and call ``on_step`` with it. The run
    ends early with a status other than "walking" when the walker falls (hip below
    ``options.min_hip_height`` or torso below the hip), when no impact comes within
    ``options.max_step_time``, when the state stops being finite, or (``options.check_contact``) when the
    stance foot would need a pulling normal force or more friction than ``options.mu``, or the trailing
    foot would not lift off at impact. The trajectory never contains non-finite values.
    """
    opts = options or SimulationOptions()
    if steps < 0:
        raise ValueError(f"steps must be >= 0, got {steps}")
    q = np.asarray(q0, dtype=float).copy()
    dq = np.asarray(dq0, dtype=float).copy()
    if q.shape != (3,) or dq.shape != (3,) or not (np.all(np.isfinite(q)) and np.all(np.isfinite(dq))):
        raise ValueError(f"initial state must be two finite 3-vectors, got q0={q0!r}, dq0={dq0!r}")
    r = walker.params.r
    plant, law_of = _compiled_path(walker, controller, opts)
    rec = _Recorder()
    records: list[StepRecord] = []
    impacts: list[ImpactResult] = []
    stats = {"scipy_segments": 0, "compiled_segments": 0, "rhs_evaluations": 0, "integration_steps": 0}
    t = 0.0
    foot_x = 0.0

    def finish(status: str, message: str) -> SimulationResult:
        return SimulationResult(status, message, records, rec.trajectory(), impacts, stats)

    controller.start_step(t, q, dq)
    for k in range(steps):
        t_start = t
        q_start, dq_start = q.copy(), dq.copy()
        min_fn, max_ratio = math.inf, 0.0
        max_u = np.zeros(2)
        x = np.concatenate([q, dq])
        next_sample = t
        impact_state: np.ndarray | None = None
        h_next = 0.0  # compiled path: step size to try first (0: choose), kept from segment to segment
        pending = sorted((j for j in opts.jumps if j.step == k), key=lambda j: j.time)
        while True:
            t_deadline = t_start + opts.max_step_time
            t_upd = controller.next_update(t)
            t_end = min(t_deadline, t_upd) if t_upd is not None and t_upd > t else t_deadline
            t_jump = t_start + pending[0].time if pending else math.inf
            t_end = min(t_end, t_jump) if t_jump > t else t_end
            last = rec.last_time(k)
            law = law_of(t) if law_of is not None else None
            if law is None and opts.integrator == "compiled":
                raise ControllerError(
                    f"integrator='compiled': {type(controller).__name__}.compiled_law(t = {t:.4f} s) gave no law "
                    "(its torque is not a lcw.fast_hybrid law there: TrackingLaw or HZDLaw); use integrator='auto'"
                )
            if law is not None:
                seg, h_next = _segment_compiled(
                    plant, law, r, t, t_end, x, opts, t_start, next_sample, last, h_next
                )
                stats["compiled_segments"] += 1
            else:
                seg = _segment_scipy(walker, controller, t, t_end, x, opts, t_start, next_sample, last)
                stats["scipy_segments"] += 1
            stats["rhs_evaluations"] += seg.evaluations
            stats["integration_steps"] += seg.steps
            if seg.error is not None:
                return finish("diverged", f"step {k}: integration failed at t = {seg.t:.4f} s: {seg.error}")
            # Record the samples (the segment's grid and its end) and check the contact forces there.
            fx, fy = seg.sample_force[:, 0], seg.sample_force[:, 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(fy > 0.0, np.abs(fx) / np.where(fy > 0.0, fy, 1.0), math.inf)
            bad = np.flatnonzero((fy < 0.0) | (ratio > opts.mu)) if opts.check_contact else []
            n = bad[0] + 1 if len(bad) else seg.sample_t.shape[0]
            rec.extend(seg.sample_t[:n], seg.sample_x[:n], seg.sample_u[:n], seg.sample_force[:n], k, foot_x)
            if n:
                min_fn = min(min_fn, float(np.min(fy[:n])))
                max_ratio = max(max_ratio, float(np.max(ratio[:n])))
                max_u = np.maximum(max_u, np.max(np.abs(seg.sample_u[:n]), axis=0))
            if len(bad):
                i, ts = bad[0], seg.sample_t[bad[0]]
                if fy[i] < 0.0:
                    return finish(
                        "lifted_off", f"step {k}: stance normal force {fy[i]:.2f} N < 0 at t = {ts:.4f} s"
                    )
                return finish(
                    "slipped",
                    f"step {k}: stance friction ratio |F_t/F_n| = {ratio[i]:.3f} > mu = {opts.mu} at t = {ts:.4f} s",
                )
            if seg.sample_t.shape[0] > 1:
                next_sample = seg.sample_t[-2] + opts.sample_dt
            t, x, ended_by = seg.t, seg.x, seg.ended_by
            if ended_by in ("hip", "torso"):
                what = (
                    f"hip below {opts.min_hip_height:.2f} m" if ended_by == "hip" else "torso below the hip"
                )
                return finish(
                    "fell", f"step {k}: fell ({what}) at t = {t:.4f} s, q = {np.round(x[:3], 4).tolist()} rad"
                )
            if ended_by == "impact":
                impact_state = x
                break
            if t >= t_deadline - 1e-12:
                return finish("no_impact", f"step {k}: no impact within {opts.max_step_time} s")
            if pending and t >= t_jump:
                dq_new = pending.pop(0).apply(x[:3].copy(), x[3:].copy())
                x = np.concatenate([x[:3], np.asarray(dq_new, dtype=float)])
                if not (t_upd is not None and t >= t_upd):
                    continue
            controller.update(t, x[:3], x[3:])
        q_pre, dq_pre = impact_state[:3].copy(), impact_state[3:].copy()
        imp = walker.impact(q_pre, dq_pre)
        impacts.append(imp)
        step_length = float(walker.swing_foot_position(q_pre)[0])
        record = StepRecord(
            index=k,
            t_start=t_start,
            duration=t - t_start,
            q_start=q_start,
            dq_start=dq_start,
            q_pre=q_pre,
            dq_pre=dq_pre,
            q_post=imp.q_plus,
            dq_post=imp.dq_plus,
            impulse=imp.impulse,
            impulse_friction_ratio=imp.friction_ratio,
            trailing_foot_velocity=imp.trailing_foot_velocity,
            min_normal_force=min_fn,
            max_friction_ratio=max_ratio,
            max_abs_torque=max_u,
            stance_foot_x=foot_x,
            step_length=step_length,
        )
        records.append(record)
        if on_step is not None:
            on_step(record)
        if opts.check_contact:
            if imp.impulse[1] <= 0.0:
                return finish(
                    "lifted_off", f"step {k}: impact impulse {imp.impulse[1]:.3f} N s does not push up"
                )
            if imp.friction_ratio > opts.mu:
                return finish(
                    "slipped", f"step {k}: impulse friction ratio {imp.friction_ratio:.3f} > mu = {opts.mu}"
                )
            if not imp.lifts_off:
                return finish(
                    "no_liftoff",
                    f"step {k}: trailing foot vertical speed {imp.trailing_foot_velocity[1]:.4f} m/s <= 0 after impact",
                )
        foot_x += step_length
        q, dq = imp.q_plus.copy(), imp.dq_plus.copy()
        controller.start_step(t, q, dq)
    return finish("walking", f"took {steps} steps")
