"""Studies over the gait family: every member checked by the full simulator, the RHC's closed-loop orbit
at given speeds (its multipliers), and speed changes walked (the steps each one takes to settle).
``scripts/family.py`` is their front end."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from lcw.controllers import ControllerRef
from lcw.gait import GaitFamily, simulate_cycle
from lcw.model.walker import Walker
from lcw.rhc import SpeedCommandedRHC, SpeedRamp, SpeedSchedule
from lcw.walks import WalkOptions, run_walk

RHC = ControllerRef("rhc")
"""The paper's RHC, the default controller of these studies."""


def member_checks(walker: Walker, family: GaitFamily) -> list[dict[str, Any]]:
    """Each member, and one step of it by the full simulator from its post-impact state: the fixed-point
    error (largest |post-impact state - the member's|, rad and rad/s) and the step's physical measures."""
    rows = []
    for m in family.members:
        res = simulate_cycle(walker, m.gait)
        p = m.gait.params
        row: dict[str, Any] = {
            "speed": m.speed,
            "step_angle": p.step_angle,
            "step_time": p.step_time,
            "step_length": m.step_length,
            "final_velocities": list(p.final_velocities),
            "torso_post": m.gait.torso_post.tolist(),
            "cost_of_transport": m.cost_of_transport,
            "simulated_cost_of_transport": m.simulated_cost_of_transport,
            "peak_torque": m.peak_torque,
            "correction_torque": m.correction_torque,
            "unstable_multiplier": m.unstable_multiplier,
            "simulated": res.status,
        }
        if res.ok:
            s = res.steps[0]
            row.update(
                {
                    "fixed_point_error": float(
                        np.max(np.abs(np.concatenate([s.q_post - m.gait.q_plus, s.dq_post - m.gait.dq_plus])))
                    ),
                    "simulated_peak_torque": float(np.max(s.max_abs_torque)),
                    "max_friction_ratio": s.max_friction_ratio,
                    "impulse_friction_ratio": s.impulse_friction_ratio,
                    "min_normal_force": s.min_normal_force,
                    "lift_off_speed": float(s.trailing_foot_velocity[1]),
                }
            )
        rows.append(row)
    return rows


def rhc_orbits(
    walker: Walker,
    family: GaitFamily,
    speeds: Sequence[float],
    ref: ControllerRef = RHC,
    tol: float = 1e-8,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """The closed-loop orbit of the RHC ``ref`` (a name or a settings file, with its N_c and ``--set``
    overrides, :class:`lcw.controllers.ControllerRef`) walking each speed (Newton on the step map to
    max |P(z) - z| <= ``tol``, :meth:`lcw.controllers.ControllerSpec.orbit`; the deadbeat RHC holds its orbits
    to a few 1e-9), with the family's cost of transport there."""
    rows = []
    for v in speeds:
        spec = ref.make(walker, speed=SpeedSchedule.constant(v), family=family)
        orbit = spec.orbit(walker, tol=tol)
        m = family.member_at(v)
        assert spec.gait is not None  # a speed command's spec has the orbit it starts on
        row = {
            "speed": v,
            "period": orbit.period,
            "step_length": orbit.step_length,
            "peak_torque": float(np.max(orbit.peak_torque)),
            "dominant_multiplier": orbit.dominant,
            "cost_of_transport": m.cost_of_transport if abs(m.speed - v) < 1e-9 else None,
            "unstable_multiplier": float(np.max(np.abs(np.linalg.eigvals(spec.gait.monodromy)))),
        }
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


def speed_changes(
    walker: Walker,
    family: GaitFamily,
    changes: Sequence[tuple[float, float]],
    ref: ControllerRef = RHC,
    ramp: SpeedRamp | None = None,
    settle_steps: int = 10,
    progress: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Walk each change ``(from, to)`` (m/s) under the RHC ``ref`` (as in :func:`rhc_orbits`): two steps at
    ``from`` (no perturbation), then ``to`` for ``settle_steps`` steps; the steps it took to settle to 1 %,
    the peak torque, the largest friction ratio and the largest torso error against the orbit each step aimed
    at; ``step_times``: the duration each step from the change on was planned with (s: the orbit's t_f, or
    held towards the previous step's, :class:`lcw.rhc.SpeedRamp`)."""
    rows = []
    for a, b in changes:
        schedule = SpeedSchedule(((0, float(a)), (2, float(b))))
        spec = ref.make(walker, speed=schedule, family=family, ramp=ramp)
        report = run_walk(spec, walker, WalkOptions(steps=2 + settle_steps, torso_offset=0.0, torso_rate=0.0))
        change = report.speed_changes()[1]
        assert isinstance(report.controller, SpeedCommandedRHC)  # the RHC of a speed command
        row = {
            "from": a,
            "to": b,
            "status": report.result.status,
            "settle_steps": change["steps"],
            "planned": report.planned_speeds[2:],
            "step_times": report.controller.durations[2:],
            "peak_torque": report.peak_torque,
            "max_friction_ratio": max((r.record.max_friction_ratio for r in report.rows), default=None),
            "max_torso_error": max(report.torso_errors, default=None),
        }
        rows.append(row)
        if progress is not None:
            progress(row)
    return rows


def step_reach(
    walker: Walker,
    family: GaitFamily,
    start: float,
    speeds: Sequence[float],
    step_times: Sequence[float],
    ref: ControllerRef = RHC,
) -> list[dict[str, Any]]:
    """How far one step can go: after two steps walked on the orbit at ``start`` (m/s; no perturbation), the
    first decision of the RHC ``ref`` (as in :func:`rhc_orbits`) aiming at the
    orbit at each of ``speeds`` (m/s), in its own t_f and in each of ``step_times`` (s), previewed from the
    post-impact state the walk reached (:meth:`lcw.rhc.RHCController.preview`, the decision a speed change
    previews): per speed and step time, the predicted torso error, whether the decision failed, and the peak
    |u| of its plan."""
    spec = ref.make(walker, speed=SpeedSchedule.constant(start), family=family)
    report = run_walk(spec, walker, WalkOptions(steps=2, torso_offset=0.0, torso_rate=0.0))
    last = report.result.steps[-1]
    t, q, dq = last.t_start + last.duration, last.q_post, last.dq_post
    ctl = report.controller
    assert isinstance(ctl, SpeedCommandedRHC)  # the RHC of a speed command
    rows = []
    for v in speeds:
        gait = ctl.gait(float(v))
        for step_time in [None, *step_times]:
            record = ctl.rhc.preview(gait, t, q, dq, step_time)
            rows.append(
                {
                    "speed": float(v),
                    "orbit_step_time": gait.step_time,
                    "step_time": gait.step_time if step_time is None else float(step_time),
                    "failed": record.failed,
                    "predicted_error": record.predicted_error,
                    "peak_torque": record.peak_torque,
                }
            )
    return rows
