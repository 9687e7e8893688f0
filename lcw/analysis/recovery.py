"""Recovery from disturbances (:mod:`lcw.analysis.disturbances`): a walk from a controller's orbit, and
whether the walker recovers, after how many steps, at what peak torque.

Every scenario runs a closed-loop walk from the nominal post-impact fixed point z* of a controller
(:mod:`lcw.analysis.poincare`) under :func:`lcw.sim.simulate` with all its physical checks. Generic over the
controller: a *builder* ``Walker -> Controller`` (the walker passed is the controller's model, which may
differ from the simulated plant).

Recovery criteria (section error ``e_k = max |z_k - z*|`` after step k, in rad and rad/s):
pushes recover when ``e_k <= tol`` from some step on to the end of the run; model error and slopes move
the orbit, so they recover when the run settles on a periodic orbit, ``max |z_{k+1} - z_k| <= tol``;
noise keeps the walker off any orbit, so a noisy run recovers when it walks all its steps.

:func:`run_push` and :func:`run_disturbed` walk on lcw's simulator or, given an ``engine``
(:class:`Engine`, e.g. :class:`lcw.engines.MujocoEngine`), on it: the same disturbances, applied
by that engine (on MuJoCo a push is a force over a short window, :mod:`lcw.engines.mujoco_pushes`), judged
alike against the same orbit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from lcw.analysis.disturbances import ControllerBuilder, Disturbances, NoisyController, Push, PushEffect
from lcw.analysis.section import from_section, post_impact, section_error
from lcw.errors import DisturbanceError
from lcw.model.parameters import within_torque_limit
from lcw.model.variants import sloped_walker, walker_with
from lcw.model.walker import Walker, load_walker
from lcw.sim import Controller, Engine, SimulationOptions, SimulationResult, StepRecord, simulate

if TYPE_CHECKING:
    from collections.abc import Callable

    from typing_extensions import Unpack


@dataclass
class Outcome:
    """Result of one disturbance run.

    Attributes:
        scenario: what was done (text); recovered: see the module doc; status: the simulator's.
        steps_to_recover: steps after the disturbance until the criterion holds for good (-1 if never).
        peak_torque: max |u| over the run (N m); steps_taken; final_error: last e_k or |z_{k+1} - z_k|.
        message: the simulator's message; extra: scenario-specific numbers.
    """

    scenario: str
    recovered: bool
    status: str
    steps_taken: int
    steps_to_recover: int
    peak_torque: float
    final_error: float
    message: str
    extra: dict = field(default_factory=dict)
    result: SimulationResult | None = field(default=None, repr=False)

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "scenario": self.scenario,
            "recovered": self.recovered,
            "status": self.status,
            "steps_taken": self.steps_taken,
            "steps_to_recover": self.steps_to_recover,
            "peak_torque_Nm": self.peak_torque,
            "final_error": self.final_error,
            "message": self.message,
            **self.extra,
        }


def _settle_index(errors: np.ndarray, tol: float) -> int:
    """Smallest k with errors[k:] <= tol (len(errors) if the last one is above tol)."""
    k = len(errors)
    while k > 0 and errors[k - 1] <= tol:
        k -= 1
    return k


def _peak(res: SimulationResult) -> float:
    return float(np.abs(res.trajectory.u).max()) if res.trajectory.u.size else math.nan


def _simulate(
    plant: Walker,
    controller: Controller,
    q: np.ndarray,
    dq: np.ndarray,
    steps: int,
    options: SimulationOptions | None,
    on_step: Callable[[StepRecord], bool | None] | None = None,
    *,
    engine: Engine | None = None,
    step_time: float | None = None,
    z_star: np.ndarray | None = None,
    model: Walker | None = None,
) -> SimulationResult:
    """:func:`lcw.sim.simulate`, or ``engine``'s walk (``step_time``: the orbit's step duration, s;
    ``z_star``: the orbit's section state, whose stance angle is minus the orbit's step angle; ``model``: the
    controller's rigid model, default ``plant``). Raises :class:`lcw.errors.DisturbanceError` for an engine
    without ``step_time`` or ``z_star``."""
    if engine is None:
        return simulate(plant, controller, q, dq, steps, options, on_step)
    if step_time is None or z_star is None:
        raise DisturbanceError(
            f"a walk on the {engine.name} engine needs the orbit's step duration (step_time) and section "
            "state (z_star)",
            "step_time",
        )
    step_angle = -float(z_star[0])
    return engine.simulate(plant, controller, q, dq, steps, options, on_step, step_angle, model=model)


def run_push(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    push: Push,
    *,
    steps: int = 12,
    tol: float = 1e-3,
    settled_fraction: float = 0.1,
    model: Walker | None = None,
    options: SimulationOptions | None = None,
    engine: Engine | None = None,
    step_time: float | None = None,
) -> Outcome:
    """Walk from z* with ``push``; recovered when e_k <= tol from some step after the push to the end.

    The run stops early (recovered) once e_k <= tol * settled_fraction after the push: back on the
    orbit to well within the tolerance, where the orbit's own stability keeps it (on an ``engine``, which
    reports its pushes at the run's end, from the step after the push's on). ``result`` holds the
    simulation. With ``engine`` the walk runs on it (:func:`_simulate`; ``step_time``, the orbit's step
    duration in s, is then needed).
    """
    z_star = np.asarray(z_star, dtype=float)
    log: list[PushEffect] = []
    base = options or SimulationOptions()
    opts = SimulationOptions(**{**base.__dict__, "jumps": (push.jump(plant, log),)})
    q, dq = from_section(z_star)
    records: list[StepRecord] = []

    def on_step(rec: StepRecord) -> bool:
        records.append(rec)
        pushed = bool(log) if engine is None else rec.index > push.step
        return (
            pushed
            and rec.index >= push.step
            and section_error(post_impact(rec), z_star) <= tol * settled_fraction
        )

    controller = builder(model or plant)
    res = _simulate(
        plant,
        controller,
        q,
        dq,
        steps,
        opts,
        on_step,
        engine=engine,
        step_time=step_time,
        z_star=z_star,
        model=model,
    )
    applied = bool(log) or any(j.index == 0 for j in res.jumps)
    settled = res.ok and len(res.steps) < steps
    err = np.array([section_error(post_impact(r), z_star) for r in records])
    k = _settle_index(err, tol)
    walked = res.ok
    recovered = walked and applied and k < len(err)
    extra = {
        "push_point": push.point,
        "push_impulse_Ns": push.impulse,
        "push_step": push.step,
        "push_time_s": push.time,
    }
    if log:
        extra["ground_impulse_Ns"] = log[0].ground_impulse.tolist()
        extra["ground_friction_ratio"] = log[0].ground_friction_ratio
    elif applied:  # an engine's force over a window, the ground's impulse measured
        lam = np.asarray(next(j for j in res.jumps if j.index == 0).ground_impulse, dtype=float)
        extra["ground_impulse_Ns"] = lam.tolist()
        extra["ground_friction_ratio"] = abs(lam[0]) / lam[1] if lam[1] > 0.0 else math.inf
    peaks = [float(np.max(r.max_abs_torque)) for r in records]
    if res.trajectory.u.size:
        peaks.append(_peak(res))
    status = res.status if applied else "push_not_applied"
    return Outcome(
        scenario=(
            f"push {push.impulse:+.2f} N s on the {push.point} at t = {push.time:.3f} s of step {push.step}"
        ),
        recovered=recovered,
        status=status,
        steps_taken=len(records),
        steps_to_recover=(k - push.step) if recovered else -1,
        peak_torque=max(peaks) if peaks else math.nan,
        final_error=float(err[-1]) if err.size else math.nan,
        message=f"back on the orbit after {len(records)} steps" if settled else res.message,
        extra=extra,
        result=res,
    )


def largest_push(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    point: str,
    direction: float,
    *,
    step: int = 1,
    time: float = 0.4,
    steps: int = 12,
    tol: float = 1e-3,
    torque_limit: float | None = None,
    resolution: float = 0.5,
    start: float = 2.0,
    max_impulse: float = 200.0,
    options: SimulationOptions | None = None,
    memo: dict[float, Outcome] | None = None,
) -> tuple[float, Outcome | None, Outcome | None]:
    """The largest push magnitude (N s) in ``direction`` (+1 forward, -1 backward) that is recovered
    (and, with ``torque_limit``, with peak |u| <= torque_limit N m), to within ``resolution`` N s.

    Doubling from ``start`` until a failure, then bisection; assumes recovery is monotone in the
    magnitude along the bracket (a bisection cannot see isolated failing islands below it).
    ``memo`` (magnitude -> outcome) keeps the runs for another search of the same push, e.g. with and
    without the torque limit. Returns (magnitude, outcome at it, outcome of the smallest failure found).
    """
    memo = {} if memo is None else memo

    def trial(mag: float) -> Outcome:
        if mag not in memo:
            memo[mag] = run_push(
                plant,
                builder,
                z_star,
                Push(point, direction * mag, step, time),
                steps=steps,
                tol=tol,
                options=options,
            )
        return memo[mag]

    def ok(o: Outcome) -> bool:
        return o.recovered and (torque_limit is None or within_torque_limit(o.peak_torque, torque_limit))

    lo, lo_out = 0.0, None
    hi, hi_out = start, trial(start)
    while ok(hi_out):
        lo, lo_out = hi, hi_out
        if hi >= max_impulse:
            return lo, lo_out, None
        hi = min(2.0 * hi, max_impulse)
        hi_out = trial(hi)
    while hi - lo > resolution:
        mid = 0.5 * (lo + hi)
        out = trial(mid)
        if ok(out):
            lo, lo_out = mid, out
        else:
            hi, hi_out = mid, out
    return lo, lo_out, hi_out


def _run_to_orbit(
    plant: Walker,
    controller: Controller,
    z0: np.ndarray,
    steps: int,
    tol: float,
    z_star: np.ndarray,
    options: SimulationOptions | None,
    engine: Engine | None = None,
    step_time: float | None = None,
    model: Walker | None = None,
) -> tuple[SimulationResult, np.ndarray, int]:
    q, dq = from_section(z0)
    res = _simulate(
        plant,
        controller,
        q,
        dq,
        steps,
        options,
        engine=engine,
        step_time=step_time,
        z_star=z_star,
        model=model,
    )
    zs = np.array([post_impact(r) for r in res.steps]).reshape(-1, 5)
    change = np.abs(np.diff(np.vstack([z0, zs]), axis=0)).max(axis=1) if len(zs) else np.array([])
    return res, change, _settle_index(change, tol)


def run_orbit_shift(
    scenario: str,
    plant: Walker,
    controller: Controller,
    z_star: ArrayLike,
    *,
    steps: int = 15,
    tol: float = 1e-3,
    options: SimulationOptions | None = None,
    extra: dict | None = None,
    engine: Engine | None = None,
    step_time: float | None = None,
    model: Walker | None = None,
) -> Outcome:
    """Walk from z* under a persistent disturbance (model error, slope): recovered when the run
    settles on a periodic orbit, max |z_{k+1} - z_k| <= tol from some step to the end; reports the new
    orbit's offset from z*, its period and speed. ``engine``, ``step_time`` and ``model`` (the controller's
    rigid model): as for :func:`run_push`."""
    z_star = np.asarray(z_star, dtype=float)
    res, change, k = _run_to_orbit(
        plant, controller, z_star, steps, tol, z_star, options, engine, step_time, model
    )
    recovered = res.ok and k < len(change)
    info = dict(extra or {})
    if res.steps:
        last = res.steps[-1]
        z_last = post_impact(last)
        info.update(
            {
                "orbit_z": z_last.tolist(),
                "orbit_offset": float(np.abs(z_last - z_star).max()),
                "orbit_period_s": last.duration,
                "orbit_speed_m_per_s": last.step_length / last.duration,
            }
        )
    return Outcome(
        scenario=scenario,
        recovered=recovered,
        status=res.status,
        steps_taken=len(res.steps),
        steps_to_recover=k if recovered else -1,
        peak_torque=_peak(res),
        final_error=float(change[-1]) if change.size else math.nan,
        message=res.message,
        extra=info,
        result=res,
    )


def run_disturbed(
    model: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    disturbances: Disturbances,
    *,
    steps: int = 30,
    tol: float = 1e-3,
    options: SimulationOptions | None = None,
    scenario: str | None = None,
    step_time: float | None = None,
    engine: Engine | None = None,
) -> Outcome:
    """Walk ``steps`` steps from z* with every disturbance of ``disturbances`` at once (the controller built
    on ``model``, the plant :meth:`Disturbances.plant`), judged as :func:`run_orbit_shift` judges it
    (recovered: settled on a periodic orbit). ``extra`` adds "walked" (all steps, every one physical),
    "average_speed_m_per_s" and the pushes' records (:meth:`Disturbances.push_records`). Random pushes, and
    a walk on ``engine`` (:func:`run_push`), need ``step_time``, the nominal step duration (s) of the orbit
    of z*."""
    plant = disturbances.plant(model)
    opts = disturbances.simulation(plant, options or SimulationOptions(), steps, step_time)
    out = run_orbit_shift(
        scenario or disturbances.describe(model),
        plant,
        disturbances.measured(builder(model)),
        z_star,
        steps=steps,
        tol=tol,
        options=opts,
        engine=engine,
        step_time=step_time,
        model=model,
    )
    res = out.result
    assert res is not None  # run_orbit_shift keeps its run
    out.extra.update(
        walked=res.ok,
        average_speed_m_per_s=res.average_speed,
        pushes=disturbances.push_records(plant, res, opts, steps, step_time),
    )
    if disturbances.random_pushes is not None:
        out.extra["random_pushes"] = disturbances.random_push_records(plant, res, opts, steps, step_time)
    return out


class OrbitShiftOptions(TypedDict, total=False):
    """The keyword options of :func:`run_orbit_shift` that :func:`run_model_error` and :func:`run_slope` pass
    on."""

    steps: int
    tol: float
    options: SimulationOptions | None


def run_model_error(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    torso_mass_factor: float,
    directory: str,
    **kwargs: Unpack[OrbitShiftOptions],
) -> Outcome:
    """The controller's model has MT * torso_mass_factor; the plant is ``plant``."""
    params = plant.params.replace(MT=plant.params.MT * torso_mass_factor)
    model = walker_with(params, directory)
    return run_orbit_shift(
        f"controller model with torso mass x{torso_mass_factor:g} "
        f"({params.MT:g} kg vs {plant.params.MT:g} kg)",
        plant,
        builder(model),
        z_star,
        extra={"torso_mass_factor": torso_mass_factor},
        **kwargs,
    )


def run_slope(
    builder: ControllerBuilder,
    z_star: ArrayLike,
    slope: float,
    model: Walker | None = None,
    **kwargs: Unpack[OrbitShiftOptions],
) -> Outcome:
    """The plant walks on a slope (rad, + downhill); the controller is built for flat ground."""
    plant = sloped_walker(slope)
    model = model or load_walker()
    return run_orbit_shift(
        f"ground slope {math.degrees(slope):+.1f} deg ({'downhill' if slope > 0 else 'uphill'})",
        plant,
        builder(model),
        z_star,
        extra={"slope_rad": slope},
        **kwargs,
    )


def run_noise(
    plant: Walker,
    builder: ControllerBuilder,
    z_star: ArrayLike,
    sigma_q: float,
    sigma_dq: float,
    *,
    period: float = 0.005,
    seed: int = 0,
    steps: int = 15,
    tol: float = 1e-2,
    options: SimulationOptions | None = None,
) -> Outcome:
    """Noisy measurements: "recovered" = all steps walked (noise keeps the walker off z*: the errors
    e_k are reported as ``max_section_error``, ``rms_section_error`` and ``steps_within_tol`` =
    the number of post-impact states with e_k <= ``tol``)."""
    z_star = np.asarray(z_star, dtype=float)
    controller = NoisyController(builder(plant), sigma_q, sigma_dq, period, seed)
    q, dq = from_section(z_star)
    res = simulate(plant, controller, q, dq, steps, options)
    err = np.array([section_error(post_impact(r), z_star) for r in res.steps])
    recovered = res.ok
    return Outcome(
        scenario=(
            f"state noise sigma_q = {sigma_q:g} rad, sigma_dq = {sigma_dq:g} rad/s, held {period * 1e3:g} ms"
            + (f", seed {seed}" if seed else "")
        ),
        recovered=recovered,
        status=res.status,
        steps_taken=len(res.steps),
        steps_to_recover=0 if recovered else -1,
        peak_torque=_peak(res),
        final_error=float(err[-1]) if err.size else math.nan,
        message=res.message,
        extra={
            "steps_within_tol": int(np.sum(err <= tol)),
            "tol": tol,
            "sigma_q_rad": sigma_q,
            "sigma_dq_rad_per_s": sigma_dq,
            "noise_period_s": period,
            "seed": seed,
            "max_section_error": float(err.max()) if err.size else math.nan,
            "rms_section_error": float(np.sqrt(np.mean(err**2))) if err.size else math.nan,
        },
    )
