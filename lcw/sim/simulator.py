"""The simulator: steps of the hybrid walker under a controller, with every physical check.

:func:`simulate` integrates the continuous dynamics (:mod:`lcw.sim.hybrid`) segment by segment between the
controller's decision instants, by SciPy (:mod:`lcw.sim.scipy_path`) or, for the segments whose law the
controller hands over, compiled (:mod:`lcw.sim.dopri`); either way the bookkeeping (decisions, pushes,
impacts, step records, contact checks) is the same code.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike

from lcw.errors import ControllerError, ModelError
from lcw.model.impact import ImpactResult
from lcw.model.point_mass import PointMassModel, point_mass_model
from lcw.model.walker import Walker
from lcw.sim.controller import CheckInstants, CompiledLaw, Controller
from lcw.sim.dopri import integrate_segment
from lcw.sim.hybrid import Guard, Segment, guard_of, swing_foot_height
from lcw.sim.options import SimulationOptions
from lcw.sim.records import JumpRecord, Recorder, SimulationResult, StepRecord
from lcw.sim.scipy_path import integrate_segment_scipy


def _segment_compiled(
    plant: PointMassModel,
    law: CompiledLaw,
    args: tuple,
    r: float,
    t: float,
    t_end: float,
    x: np.ndarray,
    opts: SimulationOptions,
    t_start: float,
    next_sample: float,
    last: float,
    first_step: float,
    guard: Guard,
    checks: CheckInstants | None,
) -> tuple[Segment, float]:
    """The same as :func:`lcw.sim.scipy_path.integrate_segment_scipy` for the closed loop ``plant`` + ``law``
    (kernel arguments ``args``), in one compiled call, through the controller's ``checks``; also returns the
    step size to try next (s)."""
    return integrate_segment(
        plant,
        args,
        law.accuracy_factor,
        t,
        t_end,
        x,
        rtol=opts.rtol,
        atol=opts.atol,
        step_start=t_start,
        min_hip_height=opts.min_hip_height,
        hip_radius=r,
        sample_start=next_sample,
        sample_dt=opts.sample_dt,
        last_sample=last,
        first_step=first_step,
        guard=guard.kernel_args(),
        checks=checks,
        mu=opts.mu if opts.check_contact else None,
    )


def _compiled_path(
    walker: Walker, controller: Controller, opts: SimulationOptions
) -> tuple[PointMassModel | None, Callable[[float], CompiledLaw | None] | None]:
    """(plant point-mass model, ``controller.law``) if the compiled integrator may be used, else
    (None, None); with ``integrator="compiled"`` an error says why it may not."""
    if opts.integrator == "scipy":
        return None, None
    law_of = getattr(controller, "law", None)
    if not callable(law_of):
        if opts.integrator == "compiled":
            raise ControllerError(
                f"integrator='compiled' needs a controller that hands over its law, law(t) "
                f"(lcw.sim.LawController); {type(controller).__name__} has none: "
                "use integrator='auto' or 'scipy'"
            )
        return None, None
    plant, reason = point_mass_model(walker)
    if plant is None:
        if opts.integrator == "compiled":
            raise ModelError(f"integrator='compiled' needs a point-mass plant: {reason}")
        return None, None
    return plant, law_of


def simulate(
    walker: Walker,
    controller: Controller,
    q0: ArrayLike,
    dq0: ArrayLike,
    steps: int,
    options: SimulationOptions | None = None,
    on_step: Callable[[StepRecord], bool | None] | None = None,
) -> SimulationResult:
    """Simulate ``steps`` steps of the hybrid walker from the single-support state (q0, dq0).

    Each step: integrate eq. (1) under ``controller`` until the guard (the controller's ``guard`` if it has
    one, else :class:`lcw.sim.FootContact`; :mod:`lcw.sim.hybrid`), apply the
    impact map of eqs. (7)-(10), record a :class:`StepRecord` and call ``on_step`` with it; if ``on_step``
    returns True the run ends there, physical so far, with status "walking" (e.g. back on an orbit). The run
    ends early with a status other than "walking" when the walker falls (hip below
    ``options.min_hip_height`` or torso below the hip), when no impact comes within
    ``options.max_step_time``, when the state stops being finite, or (``options.check_contact``) when the
    stance foot would need a pulling normal force or more friction than ``options.mu``, or the trailing
    foot would not lift off at impact, and ("off_ground") when the guard ends a step with the swing foot
    farther from the ground than the guard's tolerance. Velocity jumps (``options.jumps``) act at their time
    after the actual start of their step; the applied ones are in ``result.jumps``. The trajectory never
    contains non-finite values.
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
    checks_of = getattr(controller, "checks", None) if law_of is not None else None
    rec = Recorder()
    records: list[StepRecord] = []
    impacts: list[ImpactResult] = []
    stats = {"scipy_segments": 0, "compiled_segments": 0, "rhs_evaluations": 0, "integration_steps": 0}
    t = 0.0
    foot_x = 0.0
    applied: list[JumpRecord] = []

    def finish(status: str, message: str) -> SimulationResult:
        return SimulationResult(status, message, records, rec.trajectory(), impacts, stats, applied)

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
        pending = sorted(
            (i for i, j in enumerate(opts.jumps) if j.step == k), key=lambda i: opts.jumps[i].time
        )
        step_guard = guard_of(controller)
        compiled_guard = step_guard.kernel_args() is not None
        while True:
            t_deadline = t_start + opts.max_step_time
            t_upd = controller.next_update(t)
            t_end = min(t_deadline, t_upd) if t_upd is not None and t_upd > t else t_deadline
            t_jump = t_start + opts.jumps[pending[0]].time if pending else math.inf
            t_end = min(t_end, t_jump) if t_jump > t else t_end
            last = rec.last_time(k)
            law = law_of(t) if law_of is not None and compiled_guard else None
            args = law.kernel_args() if law is not None else None
            # the check instants the compiled integrator passes itself, up to the controller's next call
            checks = checks_of(t) if args is not None and callable(checks_of) else None
            if checks is not None:
                t_upd = checks.until
                t_end = min(t_deadline, t_upd) if t_upd > t else t_deadline
                t_end = min(t_end, t_jump) if t_jump > t else t_end
            if args is None and opts.integrator == "compiled":
                raise ControllerError(
                    f"integrator='compiled': {type(controller).__name__}.law(t = {t:.4f} s) "
                    "gave no law with a compiled form (lcw.kernels.laws) there, or its guard has none; "
                    "use integrator='auto'"
                )
            if args is not None:
                assert plant is not None and law is not None  # args are those of a compiled law
                seg, h_next = _segment_compiled(
                    plant,
                    law,
                    args,
                    r,
                    t,
                    t_end,
                    x,
                    opts,
                    t_start,
                    next_sample,
                    last,
                    h_next,
                    step_guard,
                    checks,
                )
                stats["compiled_segments"] += 1
            else:
                seg = integrate_segment_scipy(
                    walker, controller, t, t_end, x, opts, t_start, next_sample, last, step_guard
                )
                stats["scipy_segments"] += 1
            stats["rhs_evaluations"] += seg.evaluations
            stats["integration_steps"] += seg.steps
            if seg.error is not None:
                return finish("diverged", f"step {k}: integration failed at t = {seg.t:.4f} s: {seg.error}")
            # Record the samples (the segment's grid and its end) and check the contact forces there.
            fx, fy = seg.sample_force[:, 0], seg.sample_force[:, 1]
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio = np.where(fy > 0.0, np.abs(fx) / np.where(fy > 0.0, fy, 1.0), math.inf)
            bad: np.ndarray | list[int] = (
                np.flatnonzero((fy < 0.0) | (ratio > opts.mu)) if opts.check_contact else []
            )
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
                    f"step {k}: stance friction ratio |F_t/F_n| = {ratio[i]:.3f} > mu = {opts.mu} "
                    f"at t = {ts:.4f} s",
                )
            if seg.next_sample is not None:
                next_sample = seg.next_sample
            elif seg.sample_t.shape[0] > 1:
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
                index = pending.pop(0)
                dq_new = np.asarray(opts.jumps[index].apply(x[:3].copy(), x[3:].copy()), dtype=float)
                applied.append(JumpRecord(index, k, t, x[:3].copy(), x[3:].copy(), dq_new.copy()))
                x = np.concatenate([x[:3], dq_new])
                # the controller is called if the jump came at one of its instants
                due = t_upd is not None and t >= t_upd
                if checks is not None:
                    due = due or bool(np.any(checks.times == t))
                if not due:
                    continue
            controller.update(t, x[:3], x[3:])
        q_pre, dq_pre = impact_state[:3].copy(), impact_state[3:].copy()
        height = swing_foot_height(q_pre, r)
        if abs(height) > step_guard.tolerance + 1e-9:
            return finish(
                "off_ground",
                f"step {k}: the guard ended the step at t = {t:.4f} s with the swing foot {height:.3g} m "
                f"from the ground (tolerance {step_guard.tolerance:g} m)",
            )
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
        stop = bool(on_step(record)) if on_step is not None else False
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
                    f"step {k}: trailing foot vertical speed {imp.trailing_foot_velocity[1]:.4f} m/s <= 0 "
                    "after impact",
                )
        if stop:
            return finish("walking", f"stopped after {k + 1} of {steps} steps (on_step)")
        foot_x += step_length
        q, dq = imp.q_plus.copy(), imp.dq_plus.copy()
        controller.start_step(t, q, dq)
    return finish("walking", f"took {steps} steps")
