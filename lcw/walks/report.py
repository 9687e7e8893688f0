"""The report of a walk (:class:`WalkReport`): one :class:`StepRow` per step for the table, the JSON, the
summary line, and what the figures of :mod:`lcw.visualization` need."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from lcw.controllers import ControllerSpec
from lcw.model.ground import Ground
from lcw.model.walker import Walker
from lcw.sim import Controller, SimulationResult, StepRecord, Trajectory
from lcw.walks.options import WalkOptions
from lcw.walks.orbit import Orbit


@dataclass
class StepRow:
    """One row of the per-step table (a :class:`lcw.sim.StepRecord` plus the controller's numbers).

    ``torso_error``: the post-impact torso state's distance to the orbit the step aimed at (the designed
    orbit, or the believed plant's orbit of an RHC that moves its target, or the commanded speed's orbit), at
    the section after the impact (:func:`lcw.walks.section_error`: on an engine whose impact lasts, the state
    at its end against the orbit's at the same stance angle). ``target_speed``: the commanded speed of the
    step (the orbit's without a command), ``planned_speed``: the speed of the orbit the step aimed at (an
    intermediate one while a change is absorbed), m/s. ``sensed_step_height``: the step's height change as
    the controller's own measurement of the legs' angles at touchdown gives it
    (:func:`lcw.sim.blocks.sensed_step_height`; the record's ``step_height`` is the ground's), m."""

    record: StepRecord
    torso_error: float
    qp_solves: int
    qp_failures: int
    target_speed: float = math.nan
    planned_speed: float = math.nan
    sensed_step_height: float = math.nan

    @property
    def speed(self) -> float:
        """The measured speed of the step, step length / step duration (m/s)."""
        r = self.record
        return r.step_length / r.duration if r.duration > 0 else math.nan

    def to_json(self) -> dict[str, Any]:
        """The step entry of the JSON report."""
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
            "landing_foot": list(r.landing_foot),
            "step_height": r.step_height,
            "sensed_step_height": self.sensed_step_height,
            "speed": self.speed,
            "target_speed": self.target_speed,
            "planned_speed": self.planned_speed,
        }


@dataclass
class WalkReport:
    """Everything about one walk (for the table, the JSON, and the figures of :mod:`lcw.visualization`).

    Attributes:
        walker: the simulated :class:`lcw.model.Walker` (the plant; with disturbances it may differ from
            ``model``).
        spec: the controller's :class:`lcw.controllers.ControllerSpec` (``spec.gait``: the RHC's
            designed gait, with its targets and checks).
        orbit: the orbit walked on (:class:`lcw.walks.Orbit`).
        options: the :class:`lcw.walks.WalkOptions` of the run.
        controller: the controller object (for the RHC: ``controller.decisions``, one
            :class:`lcw.rhc.DecisionRecord` per decision instant).
        result: the :class:`lcw.sim.SimulationResult`.
        rows: one :class:`StepRow` per completed step.
        q0, dq0: the initial state (rad, rad/s).
        wall_time: wall-clock time of the simulation (s).
        model: the controller's model walker (None: ``walker``).
        pushes: what became of each push (:meth:`lcw.analysis.disturbances.Disturbances.push_records`).
        random_pushes: what became of each random push
            (:meth:`lcw.analysis.disturbances.Disturbances.random_push_records`).
    """

    walker: Walker
    spec: ControllerSpec
    orbit: Orbit
    options: WalkOptions
    controller: Controller
    result: SimulationResult
    rows: list[StepRow]
    q0: np.ndarray
    dq0: np.ndarray
    wall_time: float
    model: Walker | None = None
    pushes: list[dict] = field(default_factory=list)
    random_pushes: list[dict] = field(default_factory=list)

    @property
    def ground(self) -> Ground:
        """The ground walked on (:class:`lcw.model.ground.Ground`): the fixed ground, plus the rough ground
        drawn from the seed if any (:meth:`lcw.analysis.disturbances.Disturbances.walked_ground`)."""
        return self.options.disturbances.walked_ground(self.options.steps)

    @property
    def designed_cycle(self) -> Trajectory | None:
        """One period of the orbit, to overlay on figures."""
        return self.orbit.cycle

    @property
    def torso_target(self) -> np.ndarray:
        """The orbit's post-impact torso state S1^f (rad, rad/s)."""
        return self.orbit.torso_target

    @property
    def tolerance(self) -> float:
        """Convergence tolerance on the torso error."""
        return self.options.tolerance

    @property
    def u_max(self) -> float:
        """Torque bound (N m)."""
        return self.spec.limits.u_max

    @property
    def mu(self) -> float:
        """Friction coefficient."""
        return self.spec.limits.mu

    @property
    def torso_errors(self) -> list[float]:
        """Torso error at the section after each impact (:func:`lcw.walks.section_error`)."""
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
        log = getattr(self.controller, "log", None)
        return [] if log is None else log.decision_times()

    @property
    def decision_time_median(self) -> float:
        """Median decision time (s), NaN if none."""
        times = self.decision_times
        return float(np.median(times)) if times else math.nan

    @property
    def speeds(self) -> list[float]:
        """The measured speed of each step (m/s)."""
        return [row.speed for row in self.rows]

    @property
    def target_speeds(self) -> list[float]:
        """The commanded speed of each step (m/s)."""
        return [row.target_speed for row in self.rows]

    @property
    def planned_speeds(self) -> list[float]:
        """The speed of the orbit each step aimed at (m/s)."""
        return [row.planned_speed for row in self.rows]

    @property
    def replay_note(self) -> str | None:
        """The speed command, for the replay's caption (None without one)."""
        if self.spec.speed is None:
            return None
        per_step = " ".join(f"{v:.2f}" for v in self.speeds)
        return f"speed command {self.spec.speed.text()} m/s; measured per step: {per_step} m/s"

    @property
    def speed_track(self) -> Any:
        """Each step's commanded speed, for the replay's speed bars (None without a speed command)."""
        if self.spec.speed is None or not self.rows:
            return None
        from lcw.visualization.speed_track import SpeedTrack  # the replay's module: not needed by sweeps

        return SpeedTrack(tuple(self.target_speeds[: len(self.result.steps)]))

    def speed_changes(self, tolerance: float = 0.01) -> list[dict[str, Any]]:
        """Each commanded speed of the schedule (none without a command): its first step, and the step from
        which on every measured speed until the next change is within ``tolerance`` (relative) of it
        (``settled_at``, None if never), and ``steps``: settled_at - step + 1, the steps it took."""
        schedule = self.spec.speed
        if schedule is None:
            return []
        out = []
        bounds = [s for s, _ in schedule.entries[1:]] + [len(self.rows)]
        for (step, speed), end in zip(schedule.entries, bounds, strict=True):
            measured = self.speeds[step:end]
            settled = None
            for i in range(len(measured)):
                if all(abs(v - speed) <= tolerance * speed for v in measured[i:]):
                    settled = step + i
                    break
            done = step < len(self.rows) and (end <= len(self.rows))
            out.append(
                {
                    "step": step,
                    "speed": speed,
                    "settled_at": settled if done else None,
                    "steps": None if settled is None or not done else settled - step + 1,
                }
            )
        return out

    @property
    def peak_torque(self) -> float:
        """Largest |u| over the run (N m)."""
        return max((float(np.max(r.record.max_abs_torque)) for r in self.rows), default=0.0)

    def to_json(self) -> dict[str, Any]:
        """The report (q, dq in the paper's coordinates; pre = just before the impact that ends the step,
        post = just after it, relabeled). Everything but ``timing`` is a function of the inputs: two identical
        runs give identical JSON there."""
        wp = self.walker.params
        q_end = None if self.orbit.cycle is None or not len(self.orbit.cycle.t) else self.orbit.cycle
        step_angle: float | None
        final_velocities: list[float] | None
        if self.spec.gait is not None:
            p = self.spec.gait.params
            step_angle, final_velocities = p.step_angle, list(p.final_velocities)
            z2_final, dz2_final = self.spec.gait.z2_final.tolist(), self.spec.gait.dz2_final.tolist()
        else:  # the controller's own orbit: its pre-impact state is the last sample of its cycle
            z2_final = q_end.q[-1, :2].tolist() if q_end is not None else None
            dz2_final = q_end.dq[-1, :2].tolist() if q_end is not None else None
            step_angle, final_velocities = (z2_final[0] if z2_final else None), dz2_final
        settings = self.spec.settings
        return {
            "params": {
                "steps": self.options.steps,
                "torso_offset": self.options.torso_offset,
                "torso_rate": self.options.torso_rate,
                "step_angle": step_angle,
                "step_time": self.orbit.period,
                "final_velocities": final_velocities,
                "decisions": getattr(settings, "decisions", None),
                "controller": self.spec.name,
                "u_max": self.u_max,
                "mu": self.mu,
                "walker": {"m": wp.m, "MH": wp.MH, "MT": wp.MT, "r": wp.r, "l": wp.l, "g": wp.g},
            },
            "target": {
                "torso_post": [float(self.torso_target[0]), float(self.torso_target[1])],
                "z2_final": z2_final,
                "dz2_final": dz2_final,
            },
            "engine": self.result.engine,
            "steps": [
                {
                    **row.to_json(),
                    **({"contact": c.to_json()} if (c := self._contact(row)) is not None else {}),
                }
                for row in self.rows
            ],
            "status": self.result.status,
            "message": self.result.message,
            "converged_at": self.converged_at,
            "peak_torque": self.peak_torque,
            "average_speed": self.result.average_speed,
            "speed_command": self._speed_command(),
            "disturbances": self.disturbance_record(),
            "rescues": self.rescues(),
            "overdue": self.overdue(),
            "timing": {
                "wall_time_s": self.wall_time,
                "realtime_factor": self.realtime_factor,
                "decision_time_median_s": self.decision_time_median,
            },
        }

    def _speed_command(self) -> dict[str, Any] | None:
        spec = self.spec
        if spec.speed is None:
            return None
        return {
            "schedule": [[s, v] for s, v in spec.speed.entries],
            "max_change_per_step": spec.ramp.max_change if spec.ramp is not None else None,
            "family_range": list(spec.family.speed_range) if spec.family is not None else None,
            "changes": self.speed_changes(),
        }

    def rescues(self) -> list[dict[str, Any]]:
        """The steps the RHC's rescue took over (:class:`lcw.rhc.PathRescue`): "step" and "t_s", the time (s)
        from which the orbit's virtual constraints held it; empty for a controller without a rescue."""
        log = getattr(self.controller, "log", None)
        return self._steps_at([] if log is None else log.rescues)

    def overdue(self) -> list[dict[str, Any]]:
        """The steps that outlasted their plan and whose posture was held (:class:`lcw.rhc.OverdueStep`):
        "step" and "t_s", the time (s) from which; empty for a controller without it."""
        log = getattr(self.controller, "log", None)
        return self._steps_at(getattr(log, "overdue", []) if log is not None else [])

    def _steps_at(self, times: list[float]) -> list[dict[str, Any]]:
        starts = [row.record.t_start for row in self.rows]
        if self.rows:  # and the step in progress when the walk ended
            starts.append(self.rows[-1].record.t_start + self.rows[-1].record.duration)
        step = [max(0, int(np.searchsorted(starts, t, side="right")) - 1) for t in times]
        return [{"step": k, "t_s": float(t)} for k, t in zip(step, times, strict=True)]

    def disturbance_record(self) -> dict[str, Any]:
        """The run's disturbances (:meth:`lcw.analysis.disturbances.Disturbances.as_dict`), each push with
        what became of it, and the random pushes with each one drawn (``drawn``) and what became of it."""
        d = self.options.disturbances
        record = {**d.as_dict(self.model or self.walker, self.options.steps), "pushes": self.pushes}
        if record["random_pushes"] is not None:
            record["random_pushes"] = {**record["random_pushes"], "drawn": self.random_pushes}
        return record

    def disturbance_summary(self) -> str:
        """One line: the disturbances applied (and the pushes that did not act, with why)."""
        d = self.options.disturbances
        text = f"disturbances: {d.describe(self.model or self.walker)}"
        acted = [f"push {i + 1} at t = {p['at_s']:.3f} s" for i, p in enumerate(self.pushes) if p["applied"]]
        missed = [
            f"push {i + 1} did not act ({p['why']})" for i, p in enumerate(self.pushes) if not p["applied"]
        ]
        if d.random_pushes is not None:
            applied = sum(1 for p in self.random_pushes if p["applied"])
            acted.append(f"{applied} of {len(self.random_pushes)} random pushes acted")
        return text + "".join(f"; {item}" for item in acted + missed)

    def _contact(self, row: StepRow) -> Any:
        i = row.record.index
        return self.result.contacts[i] if i < len(self.result.contacts) else None

    def summary(self) -> str:
        """One line: converged or not, in how many steps, speed (and a line on the disturbances if any)."""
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
        changes = self.speed_changes()
        if changes:
            head += "; speed " + ", ".join(
                f"{c['speed']:g} m/s from step {c['step']} "
                + (f"settled in {c['steps']} steps" if c["steps"] is not None else "not settled")
                for c in changes
            )
        return (
            f"{head}; speed {self.result.average_speed:.3f} m/s, peak |u| {self.peak_torque:.1f} N m, "
            + (
                f"median decision {1e3 * self.decision_time_median:.1f} ms, "
                if math.isfinite(self.decision_time_median)
                else ""
            )
            + f"realtime factor {self.realtime_factor:.2f}"
            + ("" if self.options.disturbances.none else "\n" + self.disturbance_summary())
            + "".join(
                f"\nrescue: the orbit's virtual constraints held step {r['step']} from t = {r['t_s']:.3f} s"
                for r in self.rescues()
            )
            + "".join(
                f"\noverdue: step {r['step']} outlasted its plan, its posture held from t = {r['t_s']:.3f} s"
                for r in self.overdue()
            )
        )
