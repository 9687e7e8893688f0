"""A complete walk: a controller of the registry on its orbit, started with the torso perturbed, simulated
with every physical check, and its report (:class:`lcw.walks.WalkReport`: table rows, JSON, and what the
figures need).

:func:`run_walk` takes a :class:`lcw.controllers.ControllerSpec`: the RHC walks its designed gait
(started at the gait's post-impact state), the HZD its own orbit (found by Newton, ~5 s). The torso errors
are measured against that orbit's post-impact torso state. The run may be disturbed
(:attr:`lcw.walks.WalkOptions.disturbances`, :class:`lcw.analysis.disturbances.Disturbances`: pushes, a slope,
the plant's torso mass, sensor noise), unknown to the controller, which keeps its nominal model.
"""

from __future__ import annotations

import time
from collections.abc import Callable

from lcw.analysis.section import from_section, torso_error
from lcw.controllers import ControllerSpec
from lcw.engines import Engine
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions, StepRecord, simulate
from lcw.walks.options import WalkOptions
from lcw.walks.orbit import walk_orbit
from lcw.walks.report import StepRow, WalkReport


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

    def record(step: StepRecord) -> None:
        solves, failures = stats(step.index) if callable(stats) else (0, 0)
        commanded, planned, torso = (
            targets(step.index) if callable(targets) else (orbit.speed, orbit.speed, target)
        )
        if not callable(targets) and callable(aimed) and (a := aimed(step.index)) is not None:
            torso = a
        row = StepRow(
            step, torso_error(step.q_post, step.dq_post, torso), solves, failures, commanded, planned
        )
        rows.append(row)
        if on_step is not None:
            on_step(row)

    run = (options.steps, orbit.period)  # what the random pushes are drawn for
    sim = disturbances.simulation(plant, simulation or SimulationOptions(mu=spec.limits.mu), *run)
    t1 = time.perf_counter()
    measured = disturbances.measured(controller)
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
