"""A complete walk: a controller of the registry on its orbit, started with the torso perturbed, simulated
with every physical check, and its report (:class:`lcw.walks.WalkReport`: table rows, JSON, and what the
figures need).

:func:`run_walk` takes a :class:`lcw.controllers.ControllerSpec`: the RHC walks its designed gait
(started at the gait's post-impact state), the HZD its own orbit (found by Newton, ~5 s). The torso errors
are measured against that orbit's torso state at the section after each impact
(:func:`section_error`). The run may be disturbed
(:attr:`lcw.walks.WalkOptions.disturbances`, :class:`lcw.analysis.disturbances.Disturbances`: pushes, a slope,
the plant's torso mass, sensor noise), unknown to the controller, which keeps its nominal model.
"""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from lcw.analysis.section import from_section, torso_error
from lcw.controllers import ControllerSpec
from lcw.engines import Engine
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions, StepRecord, simulate
from lcw.sim.blocks import sensed_step_height
from lcw.walks.options import WalkOptions
from lcw.walks.orbit import Orbit, walk_orbit
from lcw.walks.report import StepRow, WalkReport


def impact_rotation(step: StepRecord) -> float:
    """How far the landing leg turned during the impact that ends ``step`` (rad): the post-impact stance angle
    less the swing angle just before the touchdown, q1+ - q2-. Zero on lcw's rigid engine, whose impact is
    instantaneous (eq. 8 relabels the legs); on an engine whose impact lasts (MuJoCo's), the stance leg's
    turn until the impact ended."""
    return float(step.q_post[0] - step.q_pre[1])


def section_error(step: StepRecord, orbit: Orbit, target: np.ndarray) -> float:
    """The torso error of ``step`` at the section after its impact (:func:`lcw.analysis.section.torso_error`,
    rad or rad/s): the measured post-impact torso state against the orbit aimed at when its stance leg has
    turned as far, i.e. ``target`` (its post-impact torso state S1^f) moved on by
    :meth:`lcw.walks.Orbit.torso_advance` of :func:`impact_rotation`. On lcw's engine it is the error just
    after the impact; on MuJoCo the state at the end of its impact against the orbit's at the same stance
    angle, so that the torso's motion while the impact lasts counts once."""
    aimed = np.asarray(target, dtype=float) + orbit.torso_advance(impact_rotation(step))
    return torso_error(step.q_post, step.dq_post, aimed)


def run_walk(
    spec: ControllerSpec,
    walker: Walker,
    options: WalkOptions | None = None,
    on_step: Callable[[StepRow], None] | None = None,
    simulation: SimulationOptions | None = None,
    engine: Engine | None = None,
) -> WalkReport:
    """Walk the controller of ``spec`` on ``walker`` from its orbit with the torso perturbed, and report.

    Args:
        spec: the controller (:func:`lcw.controllers.controller`).
        walker: the simulated walker (the controller's model too).
        options: the run (steps, perturbation, tolerance).
        on_step: called with each :class:`StepRow` as soon as the step is complete (progress).
        simulation: simulator options (default: the spec's friction, contact checks on).
        engine: the engine that simulates the walker (default: lcw's rigid simulator,
            :func:`lcw.sim.simulate`), e.g. :class:`lcw.engines.MujocoEngine`; the controller's model stays
            ``walker``.

    With ``options.disturbances`` the plant is :meth:`~lcw.analysis.disturbances.Disturbances.plant` of
    ``walker`` (the controller keeps ``walker`` as its model), the pushes (and the random pushes, drawn for
    ``options.steps`` steps of the orbit's step duration) are added to the simulation and the controller sees
    the noisy state. Raises :class:`lcw.errors.DisturbanceError` for a push later in its step
    than the orbit's step duration.
    """
    options = options or WalkOptions()
    disturbances = options.disturbances
    orbit = walk_orbit(spec, walker)
    disturbances.check_step_time(orbit.period)
    plant = disturbances.plant(walker)
    controller = spec.build(walker)
    q0, dq0 = from_section(orbit.z)
    q0[2] += options.torso_offset
    dq0[2] += options.torso_rate
    target = orbit.torso_target
    rows: list[StepRow] = []
    log = getattr(controller, "log", None)  # an RHC's records (lcw.rhc.RHCLog)
    stats = None if log is None else log.step_statistics
    targets = getattr(controller, "step_target", None)  # a speed command: each step's own orbit
    aimed = None if log is None else log.aimed_at  # the orbit of the believed plant, if the RHC moves it
    measured = disturbances.measured(controller)

    def record(step: StepRecord) -> None:
        solves, failures = stats(step.index) if callable(stats) else (0, 0)
        commanded, planned, torso = (
            targets(step.index) if callable(targets) else (orbit.speed, orbit.speed, target)
        )
        if not callable(targets) and callable(aimed) and (a := aimed(step.index)) is not None:
            torso = a
        noise = getattr(measured, "noise", None)  # the noise held at the impact (a NoisyController's)
        seen = step.q_post if noise is None else step.q_post + noise[:3]  # what the controller sees
        row = StepRow(
            step,
            section_error(step, orbit, torso),
            solves,
            failures,
            commanded,
            planned,
            sensed_step_height(seen, walker.params.r),
        )
        rows.append(row)
        if on_step is not None:
            on_step(row)

    run = (options.steps, orbit.period)  # what the random pushes are drawn for
    sim = disturbances.simulation(plant, simulation or SimulationOptions(mu=spec.limits.mu), *run)
    t1 = time.perf_counter()
    if engine is None:
        result = simulate(plant, measured, q0, dq0, options.steps, sim, on_step=record)
    else:
        result = engine.simulate(
            plant, measured, q0, dq0, options.steps, sim, record, orbit.step_angle, model=walker
        )
    wall = time.perf_counter() - t1
    pushes = disturbances.push_records(plant, result, sim, *run)
    drawn = disturbances.random_push_records(plant, result, sim, *run)
    return WalkReport(
        plant, spec, orbit, options, controller, result, rows, q0, dq0, wall, walker, pushes, drawn
    )
