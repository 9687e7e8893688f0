"""A complete walk: walker + gait design + controller + simulation, and its report (issue 3's JSON).

:func:`run_walk` designs the gait (:mod:`lcw.gait`), builds a controller from :data:`CONTROLLERS` (one entry
per controller: adding one is one entry), starts the walker at the designed post-impact state with the
torso perturbed, simulates with :func:`lcw.hybrid.simulate` and returns a :class:`WalkReport`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lcw.errors import ControllerError
from lcw.gait import Gait, GaitParameters, design_gait
from lcw.hybrid import Controller, SimulationOptions, SimulationResult, StepRecord, Trajectory, simulate
from lcw.model import Walker, load_walker
from lcw.rhc import RHCController, RHCSettings

ControllerBuilder = Callable[[Walker, Gait, "WalkOptions"], Controller]


@dataclass(frozen=True)
class WalkOptions:
    """What :func:`run_walk` needs besides the gait.

    Attributes:
        steps: number of steps to simulate.
        torso_offset: added to the designed post-impact torso angle (rad).
        torso_rate: added to the designed post-impact torso rate (rad/s).
        decisions: N_c, decision instants per step (RHC).
        controller: key of :data:`CONTROLLERS`.
        u_max: torque bound (N m); mu: friction coefficient (planning and checks).
        rhc: settings of the RHC (``decisions``, ``u_max`` and ``mu`` above override theirs).
        tolerance: torso error below which a step counts as converged (rad and rad/s).
    """

    steps: int = 20
    torso_offset: float = 0.03
    torso_rate: float = 0.2
    decisions: int = 10
    controller: str = "rhc"
    u_max: float = 150.0
    mu: float = 0.8
    rhc: RHCSettings = field(default_factory=RHCSettings)
    tolerance: float = 1e-3

    def __post_init__(self) -> None:
        if not isinstance(self.steps, int) or self.steps < 1:
            raise ControllerError(f"steps must be an integer >= 1, got {self.steps}")
        if not isinstance(self.decisions, int) or self.decisions < 1:
            raise ControllerError(
                f"the number of decisions per step must be an integer >= 1, got {self.decisions}"
            )
        for name in ("torso_offset", "torso_rate"):
            if not math.isfinite(getattr(self, name)):
                raise ControllerError(f"{name} must be finite, got {getattr(self, name)}")
        if abs(self.torso_offset) >= 1.0:
            raise ControllerError(
                f"torso offset {self.torso_offset} rad is not a perturbation (|offset| < 1 rad)"
            )
        if self.controller not in CONTROLLERS:
            raise ControllerError(f"unknown controller {self.controller!r}; known: {sorted(CONTROLLERS)}")
        if not self.u_max > 0 or not self.mu > 0:
            raise ControllerError(f"u_max and mu must be > 0, got {self.u_max} N m and {self.mu}")
        if not self.tolerance > 0:
            raise ControllerError(f"tolerance must be > 0, got {self.tolerance}")


def _build_rhc(walker: Walker, gait: Gait, options: WalkOptions) -> Controller:
    from dataclasses import replace

    settings = replace(options.rhc, decisions=options.decisions, u_max=options.u_max, mu=options.mu)
    return RHCController(walker, gait, settings)


@dataclass
class OwnOrbitController:
    """A controller that walks on its own periodic orbit, not the RHC gait's (the HZD baseline).

    Delegates the :class:`lcw.hybrid.Controller` protocol to ``controller`` and offers
    ``orbit_post_impact()`` (the orbit's post-impact state, where :func:`run_walk` starts) and
    ``orbit_cycle()`` (one period of it, for the figures).

    Attributes:
        controller: the wrapped controller.
        q_post, dq_post: post-impact state of its periodic orbit (rad, rad/s).
        cycle: one period of the orbit, simulated from (q_post, dq_post).
        period: the orbit's step duration (s).
    """

    controller: Controller
    q_post: np.ndarray
    dq_post: np.ndarray
    cycle: Trajectory
    period: float

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        self.controller.start_step(t, q, dq)

    def next_update(self, t: float) -> float | None:  # noqa: D102
        return self.controller.next_update(t)

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:  # noqa: D102
        self.controller.update(t, q, dq)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:  # noqa: D102
        return self.controller.torque(t, q, dq)

    def compiled_law(self, t: float) -> Any:
        """The wrapped controller's law for the compiled integrator (:class:`lcw.hybrid.CompiledLawController`),
        or None if it has none (the simulator then integrates :meth:`torque` by SciPy)."""
        law_of = getattr(self.controller, "compiled_law", None)
        return law_of(t) if callable(law_of) else None

    def orbit_post_impact(self) -> tuple[np.ndarray, np.ndarray]:
        """The orbit's post-impact state (rad, rad/s)."""
        return self.q_post, self.dq_post

    def orbit_cycle(self) -> Trajectory:
        """One period of the orbit."""
        return self.cycle


def _build_hzd(walker: Walker, gait: Gait, options: WalkOptions) -> Controller:
    """The 2001 HZD baseline (lcw.hzd) on its own periodic orbit (found by Newton, ~5 s)."""
    from lcw.hzd import build_hzd, find_hzd_orbit

    orbit = find_hzd_orbit(walker)
    cycle = simulate(walker, build_hzd(walker), orbit.q_post, orbit.dq_post, 1).trajectory
    return OwnOrbitController(build_hzd(walker), orbit.q_post, orbit.dq_post, cycle, orbit.period)


CONTROLLERS: dict[str, ControllerBuilder] = {"rhc": _build_rhc, "hzd": _build_hzd}
"""Controller builders by name: ``builder(walker, gait, options) -> Controller``. A controller may offer
``step_statistics(step) -> (qp_solves, qp_failures)`` and ``decision_times() -> list[float]`` (s) for
the report (without them those fields are 0 / NaN), and ``orbit_post_impact() -> (q_plus, dq_plus)`` if its
own periodic orbit is not the RHC gait's (e.g. the HZD baseline): the walk then starts there (perturbed) and
the torso errors are measured against it."""


def torso_error(target: np.ndarray, record: StepRecord) -> float:
    """The larger of |q3+ - q3^f| (rad) and |dq3+ - dq3^f| (rad/s) just after the impact ending ``record``,
    for the target ``(q3^f, dq3^f)``."""
    return float(max(abs(record.q_post[2] - target[0]), abs(record.dq_post[2] - target[1])))


@dataclass
class StepRow:
    """One row of the per-step table (a :class:`lcw.hybrid.StepRecord` plus the controller's numbers)."""

    record: StepRecord
    torso_error: float
    qp_solves: int
    qp_failures: int

    def to_json(self) -> dict[str, Any]:
        """The step entry of issue 3's JSON report."""
        r = self.record
        return {
            "index": r.index,
            "duration": r.duration,
            "q_pre": r.q_pre.tolist(),
            "dq_pre": r.dq_pre.tolist(),
            "q_post": r.q_post.tolist(),
            "dq_post": r.dq_post.tolist(),
            "impulse": r.impulse.tolist(),
            "min_normal_force": r.min_normal_force,
            "max_friction_ratio": r.max_friction_ratio,
            "max_abs_torque": r.max_abs_torque.tolist(),
            "torso_error": self.torso_error,
            "qp_solves": self.qp_solves,
            "qp_failures": self.qp_failures,
            "impulse_friction_ratio": r.impulse_friction_ratio,
            "trailing_foot_velocity": r.trailing_foot_velocity.tolist(),
            "step_length": r.step_length,
        }


@dataclass
class WalkReport:
    """Everything about one walk (for the table, the JSON, and the figures of lcw.visualization).

    Attributes:
        walker: the :class:`lcw.model.Walker` simulated.
        gait: the designed :class:`lcw.gait.Gait`: targets ``gait.torso_post`` (S1^f), ``gait.z2_final``,
            ``gait.dz2_final`` (S2^f), the orbit's pre/post-impact states ``gait.q_minus``, ``gait.dq_minus``,
            ``gait.q_plus``, ``gait.dq_plus``, and its checks (peak torque, forces, lift-off).
        options: the :class:`WalkOptions` of the run (steps, perturbation, controller name, N_c).
        controller: the controller object (for the RHC: ``controller.decisions``, one
            :class:`lcw.rhc.DecisionRecord` per decision instant).
        result: the :class:`lcw.hybrid.SimulationResult`: ``status``, ``message``, ``steps`` (StepRecord
            list) and the sampled ``trajectory`` (t, q, dq, u, force, step, stance_foot_x).
        rows: one :class:`StepRow` per completed step (record, torso error, QP solves / failures).
        torso_errors: the per-step torso errors after impact (rad / rad/s, the larger of the two).
        cycle (alias ``designed_cycle``): one period of the designed orbit as an :class:`lcw.hybrid.Trajectory`
            (simulated from the designed post-impact state, time from 0 to t_f), to overlay on figures.
        torso_target: S1^f = (q3^f, dq3^f) just after impact (rad, rad/s): ``gait.torso_post``, or the
            controller's own orbit (``orbit_post_impact``).
        tolerance: torso error counted as converged (= ``options.tolerance``).
        u_max: torque bound (N m); mu: friction coefficient.
        q0, dq0: the initial state (rad, rad/s).
        wall_time: wall-clock time of the simulation (s), without the gait design.
        design_time: wall-clock time of the gait design (s).
    """

    walker: Walker
    gait: Gait
    options: WalkOptions
    controller: Controller
    result: SimulationResult
    rows: list[StepRow]
    cycle: Trajectory | None
    q0: np.ndarray
    dq0: np.ndarray
    wall_time: float
    design_time: float
    target: np.ndarray | None = None

    @property
    def designed_cycle(self) -> Trajectory | None:
        """One period of the designed orbit (see :attr:`cycle`)."""
        return self.cycle

    @property
    def torso_target(self) -> np.ndarray:
        """S1^f (rad, rad/s)."""
        return np.asarray(self.gait.torso_post if self.target is None else self.target, dtype=float)

    @property
    def tolerance(self) -> float:
        """Convergence tolerance on the torso error."""
        return self.options.tolerance

    @property
    def u_max(self) -> float:
        """Torque bound (N m)."""
        return self.options.u_max

    @property
    def mu(self) -> float:
        """Friction coefficient."""
        return self.options.mu

    @property
    def torso_errors(self) -> list[float]:
        """Torso error after each impact."""
        return [row.torso_error for row in self.rows]

    @property
    def fell(self) -> bool:
        """The run did not take all its steps."""
        return not self.result.ok

    @property
    def converged_at(self) -> int | None:
        """First step index from which every torso error is <= ``options.tolerance`` (None if never)."""
        errs = self.torso_errors
        if not self.result.ok or not errs:
            return None
        tol = self.options.tolerance
        for i in range(len(errs)):
            if all(e <= tol for e in errs[i:]):
                return i
        return None

    @property
    def realtime_factor(self) -> float:
        """Simulated time / wall-clock time (> 1: faster than real time)."""
        return self.result.duration / self.wall_time if self.wall_time > 0 else math.nan

    @property
    def decision_times(self) -> list[float]:
        """Wall-clock time of each decision (s), if the controller reports it."""
        fn = getattr(self.controller, "decision_times", None)
        return list(fn()) if callable(fn) else []

    @property
    def decision_time_median(self) -> float:
        """Median decision time (s), NaN if none."""
        times = self.decision_times
        return float(np.median(times)) if times else math.nan

    @property
    def peak_torque(self) -> float:
        """Largest |u| over the run (N m)."""
        return max((float(np.max(r.record.max_abs_torque)) for r in self.rows), default=0.0)

    def to_json(self) -> dict[str, Any]:
        """The report of issue 3 (q, dq in the paper's coordinates; pre = just before the impact that ends
        the step, post = just after it, relabeled)."""
        g = self.gait
        p = g.params
        wp = self.walker.params
        z2_final, dz2_final = g.z2_final.tolist(), g.dz2_final.tolist()
        step_angle, step_time, final_velocities = p.step_angle, p.step_time, list(p.final_velocities)
        if isinstance(self.controller, OwnOrbitController) and self.cycle is not None and len(self.cycle.t):
            # The controller's own orbit (HZD): its pre-impact state is the last sample of its cycle.
            z2_final, dz2_final = self.cycle.q[-1, :2].tolist(), self.cycle.dq[-1, :2].tolist()
            step_angle, step_time, final_velocities = z2_final[0], self.controller.period, dz2_final
        return {
            "params": {
                "steps": self.options.steps,
                "torso_offset": self.options.torso_offset,
                "torso_rate": self.options.torso_rate,
                "step_angle": step_angle,
                "step_time": step_time,
                "final_velocities": final_velocities,
                "decisions": self.options.decisions,
                "controller": self.options.controller,
                "u_max": self.u_max,
                "mu": self.mu,
                "walker": {"m": wp.m, "MH": wp.MH, "MT": wp.MT, "r": wp.r, "l": wp.l, "g": wp.g},
            },
            "target": {
                "torso_post": [float(self.torso_target[0]), float(self.torso_target[1])],
                "z2_final": z2_final,
                "dz2_final": dz2_final,
            },
            "steps": [row.to_json() for row in self.rows],
            "status": self.result.status,
            "message": self.result.message,
            "converged_at": self.converged_at,
            "peak_torque": self.peak_torque,
            "average_speed": self.result.average_speed,
            "realtime_factor": self.realtime_factor,
            "decision_time_median_s": self.decision_time_median,
        }

    def summary(self) -> str:
        """One line: converged or not, in how many steps, speed."""
        n = len(self.rows)
        conv = self.converged_at
        if self.fell:
            head = f"FELL ({self.result.status}) after {n} steps: {self.result.message}"
        elif conv is None:
            head = f"walked {n} steps, NOT converged (last torso error {self.torso_errors[-1]:.2e})"
        else:
            head = (
                f"walked {n} steps, converged: torso error <= {self.options.tolerance:g} from step {conv} on"
            )
        return (
            f"{head}; speed {self.result.average_speed:.3f} m/s, peak |u| {self.peak_torque:.1f} N m, "
            + (
                f"median decision {1e3 * self.decision_time_median:.1f} ms, "
                if math.isfinite(self.decision_time_median)
                else ""
            )
            + f"realtime factor {self.realtime_factor:.2f}"
        )


def run_walk(
    options: WalkOptions | None = None,
    gait_params: GaitParameters | None = None,
    walker: Walker | None = None,
    gait: Gait | None = None,
    on_step: Callable[[StepRow], None] | None = None,
    simulation: SimulationOptions | None = None,
) -> WalkReport:
    """Design the gait (unless given), build the controller, simulate, and report.

    Args:
        options: the run (steps, perturbation, controller...).
        gait_params: gait parameters (default :class:`lcw.gait.GaitParameters`, with u_max and mu of
            ``options``); ignored if ``gait`` is given.
        walker: the walker (default :func:`lcw.model.load_walker`).
        gait: an already designed gait.
        on_step: called with each :class:`StepRow` as soon as the step is complete (progress).
        simulation: simulator options (default: mu of ``options``, contact checks on).
    """
    options = options or WalkOptions()
    walker = walker or load_walker()
    t0 = time.perf_counter()
    if gait is None:
        from dataclasses import replace

        params = gait_params or GaitParameters()
        params = replace(params, u_max=options.u_max, mu=options.mu)
        gait = design_gait(walker, params)
    design_time = time.perf_counter() - t0
    controller = CONTROLLERS[options.controller](walker, gait, options)
    orbit = getattr(controller, "orbit_post_impact", None)
    own_cycle = getattr(controller, "orbit_cycle", None)
    start_q, start_dq = orbit() if callable(orbit) else (gait.q_plus, gait.dq_plus)
    target = np.array([start_q[2], start_dq[2]], dtype=float)
    q0 = np.array(start_q, dtype=float)
    dq0 = np.array(start_dq, dtype=float)
    q0[2] += options.torso_offset
    dq0[2] += options.torso_rate
    rows: list[StepRow] = []
    stats = getattr(controller, "step_statistics", None)

    def record(step: StepRecord) -> None:
        solves, failures = stats(step.index) if callable(stats) else (0, 0)
        row = StepRow(step, torso_error(target, step), solves, failures)
        rows.append(row)
        if on_step is not None:
            on_step(row)

    sim = simulation or SimulationOptions(mu=options.mu)
    t1 = time.perf_counter()
    result = simulate(walker, controller, q0, dq0, options.steps, sim, on_step=record)
    wall = time.perf_counter() - t1
    return WalkReport(
        walker=walker,
        gait=gait,
        options=options,
        controller=controller,
        result=result,
        rows=rows,
        cycle=own_cycle() if callable(own_cycle) else gait.cycle,
        q0=q0,
        dq0=dq0,
        wall_time=wall,
        design_time=design_time,
        target=target,
    )
