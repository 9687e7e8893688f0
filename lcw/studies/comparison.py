"""The comparison of ``scripts/disturb.py --suite``: controllers side by side under the disturbances of the
goals, as a list of independent cases (one controller x one disturbance row, :func:`run_case`) and a reduction
of their results into the table, the pass counts and the figure (:mod:`lcw.studies.comparison_table`). The
numbers are the fields of :class:`lcw.studies.suite_settings.SuiteSettings`.

The rows (:func:`suite_rows`), every walk from the controller's orbit (:func:`lcw.walks.walk_orbit`):

- **push**, a row per point (hip, torso) and direction: the push envelope over the phases 0.05, 0.15, ...,
  0.75 s after the actual start of step 1 (for a controller whose nominal step T is shorter than 0.8 s the
  phases are scaled by T / 0.8 s). A phase's figure is the largest impulse I of the grid (0.5 N s, up to
  40 N s) such that every grid impulse up to I is recovered at that phase (back within ``tol`` of the orbit,
  every step physical, peak |u| <= 150 N m); the row's figure is the minimum over the phases
  (:mod:`lcw.studies.push_envelope`). With ``unlimited`` also the envelope at any torque. A push row passes
  when at no phase it is below the reference controller's (the HZD's), within the limit and, with
  ``unlimited``, at any torque;
- **slope** (-4..+4 deg every 0.5 deg) and **plant torso mass** (7..13 kg every 0.5 kg against the
  controller's 10 kg model), unknown to the controller: pass when the walker walks ``steps`` steps within
  150 N m and settles onto a periodic orbit (max |z_{k+1} - z_k| <= ``tol`` from some step to the end) whose
  speed is within 15 % of the nominal orbit's;
- **noise** (1e-3 rad / 1e-2 rad/s, 3e-3 / 3e-2 and 5e-3 / 5e-2, drawn every 5 ms and held, seeds 0..4): pass
  when it walks ``steps`` steps within 150 N m;
- **mixture**: a slope of 1 deg, the plant's torso mass off by 8 %, noise 1e-3 / 1e-2 and a 3 N s push at
  0.4 s of step 1, all at once, in the sign combinations of
  :data:`lcw.studies.suite_settings.MIXTURES`: pass as noise;
- **speed-push**: an RHC commanded from 0.8 to 1.2 m/s, and from 1.2 to 0.8 m/s, at step 2
  (:class:`lcw.rhc.SpeedSchedule`, starting on the first speed's orbit of the gait family), pushed 5 N s
  backward on the torso or forward on the hip at 0.3 s of the change's step or of the step after: pass when it
  walks ``steps`` steps within 150 N m, settles onto a periodic orbit and its last step's speed is within 2 %
  of the command. A controller that takes no speed command (the HZD) counts as neither;
- **double-push**: two pushes at 0.4 s of steps 1 and 2 (12 N s backward on the torso twice, 15 N s forward
  on the hip twice, 15 N s forward on the hip then 12 N s backward on the torso): pass as noise;
- **push-train**: the same push at 0.4 s of each of steps 1..10 (8 N s, each point and direction): pass as
  noise;
- **step-down**, **step-up**: a single step in the ground (1, 2, 3, 5 cm down; 0.5, 1, 2, 3 cm up), the
  controller told nothing, its edge 0.1, 0.3, 0.5 or 0.7 m ahead of step 2's stance foot on the controller's
  orbit (:mod:`lcw.model.ground`): pass as noise; the compact table gives the largest height walked at every
  position, every smaller one walked too.

A case is a function of (controller name, its ``--set`` overrides, row, engine, settings) alone: it builds its
walker, controller and orbit (once per process, :func:`suite_context`), so the cases can run in any order and
in any process; their results are small JSON-ready dicts.

**The engine** (:class:`lcw.studies.suite_settings.SuiteEngine`, a field of each case): lcw's rigid simulator
or MuJoCo. A row's disturbance has one description (:class:`lcw.analysis.disturbances.Disturbances`, a push
envelope's :class:`lcw.analysis.disturbances.Push`), which the engine applies its own way (on MuJoCo a push is
a force over 5 ms, :mod:`lcw.engines.mujoco_pushes`; a slope tilts gravity; a step of the ground is a box).
Every walk starts from the same state, the controller's orbit on its rigid model, and is judged by the same
rule against that orbit's post-impact state z*; on MuJoCo the post-impact state of a step is the one measured
at the end of its finite impact (:mod:`lcw.engines.mujoco_engine`).
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

from lcw.analysis.disturbances import Disturbances, Push, SensorNoise
from lcw.analysis.recovery import run_disturbed
from lcw.controllers import DEFAULT_CONTROLLER, ControllerRef, ControllerSpec
from lcw.errors import ControllerError
from lcw.model.ground import step_edges
from lcw.model.parameters import within_torque_limit
from lcw.model.walker import Walker, load_walker
from lcw.rhc import SpeedSchedule
from lcw.studies.push_envelope import push_envelope
from lcw.studies.suite_settings import (
    DIRECTIONS,
    ENGINES,
    KINDS,
    MIXTURES,
    SHORT,
    Mixture,
    PushSpec,
    SuiteEngine,
    SuiteSettings,
)
from lcw.walks import walk_orbit

if TYPE_CHECKING:
    from lcw.engines import Engine

__all__ = [
    "DIRECTIONS",
    "ENGINES",
    "KINDS",
    "MIXTURES",
    "Case",
    "Mixture",
    "Row",
    "SuiteContext",
    "SuiteEngine",
    "SuiteSettings",
    "column_label",
    "nominal_text",
    "nominal_walk",
    "run_case",
    "suite_cases",
    "suite_context",
    "suite_controllers",
    "suite_rows",
]

PERSISTENT = ("slope", "mass")
"""The row kinds that move the orbit: judged by the periodic orbit they settle onto."""


def suite_controllers() -> tuple[str, ...]:
    """The default columns: the HZD, ``rhc``, the ablation ``rhc-p`` (the push profile,
    :func:`lcw.controllers.ablations`) and the registry's default controller (once)."""
    return tuple(dict.fromkeys(("hzd", "rhc", "rhc-p", DEFAULT_CONTROLLER)))


def column_label(name: str) -> str:
    """A controller's column label: its name (the registry's default is named so)."""
    return name


@dataclass(frozen=True)
class Row:
    """One disturbance row: ``key`` (unique), ``kind`` (of :data:`KINDS`), ``label`` (the table's), ``short``
    (the figure's); a push row's ``point`` and ``direction`` (+1 forward; its phases are the settings'
    ``push_times``); the others' ``disturbances`` (their pushes at nominal times) and, for a speed change,
    the command's ``speed`` entries ((step, m/s), ...); a ground row's ``edge``: (step k, distance d m, height
    change m, + up), the edge d ahead of step k's stance foot on the controller's orbit."""

    key: str
    kind: str
    label: str
    short: str
    point: str = ""
    direction: float = 0.0
    disturbances: Disturbances = field(default_factory=Disturbances)
    speed: tuple[tuple[int, float], ...] = ()
    edge: tuple[float, ...] = ()


def _push_text(p: PushSpec) -> str:
    return f"{p[1]:+g} N s on the {p[0]}"


def _combination_rows(s: SuiteSettings) -> list[Row]:
    rows: list[Row] = []
    if "speed-push" in s.kinds:
        k = s.speed_change_step
        for before, after in s.speed_changes:
            for point, impulse in s.speed_pushes:
                for step in (k, k + 1):
                    which = "the change's step" if step == k else "the step after"
                    rows.append(
                        Row(
                            f"speed-push/{before:g}-{after:g}/{point}/{impulse:+g}/{step}",
                            "speed-push",
                            f"speed {before:g} -> {after:g} m/s at step {k}, "
                            f"{_push_text((point, impulse))} in {which}",
                            f"{before:g}->{after:g} {point} {impulse:+g} s{step}",
                            disturbances=Disturbances(
                                pushes=(Push(point, impulse, step, s.speed_push_time),)
                            ),
                            speed=((0, before), (k, after)),
                        )
                    )
    if "double-push" in s.kinds:
        for i, (first, second) in enumerate(s.double_pushes):
            pushes = (
                Push(first[0], first[1], s.push_step, s.double_push_time),
                Push(second[0], second[1], s.push_step + 1, s.double_push_time),
            )
            rows.append(
                Row(
                    f"double-push/{i + 1}",
                    "double-push",
                    f"two pushes: {_push_text(first)}, then {_push_text(second)} in the next step",
                    f"2 pushes #{i + 1}",
                    disturbances=Disturbances(pushes=pushes),
                )
            )
    if "push-train" in s.kinds:
        for point, impulse in s.train_pushes:
            steps = range(s.push_step, s.push_step + s.train_length)
            rows.append(
                Row(
                    f"push-train/{point}/{impulse:+g}",
                    "push-train",
                    f"{_push_text((point, impulse))} in each of {s.train_length} steps",
                    f"train {point} {impulse:+g}",
                    disturbances=Disturbances(
                        pushes=tuple(Push(point, impulse, k, s.train_time) for k in steps)
                    ),
                )
            )
    return rows


def suite_rows(settings: SuiteSettings, model_torso_mass: float) -> list[Row]:
    """The rows of ``settings.kinds`` (module doc), in the order of :data:`KINDS`; ``model_torso_mass`` (kg)
    is the controllers' model's (the mixtures' torso mass is off by ``mixture_mass`` of it)."""
    s = settings
    rows: list[Row] = []
    if "push" in s.kinds:
        for point in s.push_points:
            for word in s.push_directions:
                rows.append(
                    Row(
                        f"push/{point}/{word}",
                        "push",
                        f"push {point} {word}",
                        f"{point} {SHORT[word]}",
                        point,
                        DIRECTIONS[word],
                    )
                )
    if "slope" in s.kinds:
        for deg in s.slopes_deg:
            rows.append(
                Row(
                    f"slope/{deg:+g}",
                    "slope",
                    f"slope {deg:+g} deg",
                    f"slope {deg:+g}",
                    disturbances=Disturbances(slope=math.radians(deg)),
                )
            )
    if "mass" in s.kinds:
        for kg in s.torso_masses:
            rows.append(
                Row(
                    f"mass/{kg:g}",
                    "mass",
                    f"plant torso mass {kg:g} kg",
                    f"torso {kg:g} kg",
                    disturbances=Disturbances(plant_torso_mass=kg),
                )
            )
    if "noise" in s.kinds:
        for sq, sdq in s.noise_levels:
            for seed in range(s.seeds):
                rows.append(
                    Row(
                        f"noise/{sq:g}/{sdq:g}/{seed}",
                        "noise",
                        f"noise {sq:g} rad, {sdq:g} rad/s, seed {seed}",
                        f"noise {sq:g} #{seed}",
                        disturbances=Disturbances(noise=SensorNoise(sq, sdq), seed=seed),
                    )
                )
    if "mixture" in s.kinds:
        for i, m in enumerate(s.mixtures):
            push = Push(m.point, m.direction * s.mixture_push, s.push_step, s.mixture_push_time)
            d = Disturbances(
                pushes=(push,),
                slope=math.radians(m.slope * s.mixture_slope_deg),
                plant_torso_mass=model_torso_mass * (1.0 + m.mass * s.mixture_mass),
                noise=SensorNoise(*s.mixture_noise),
                seed=i,
            )
            label = (
                f"mixture {i + 1}: slope {m.slope * s.mixture_slope_deg:+g} deg, "
                f"torso {m.mass * 100 * s.mixture_mass:+g} %, {push.impulse:+g} N s on the {m.point}, noise"
            )
            rows.append(Row(f"mixture/{i + 1}", "mixture", label, f"mixture {i + 1}", disturbances=d))
    return rows + _combination_rows(s) + _ground_rows(s)


def _ground_rows(s: SuiteSettings) -> list[Row]:
    """A row per height and position of ``step_downs`` and ``step_ups`` (module doc)."""
    rows: list[Row] = []
    for kind, heights, sign in (("step-down", s.step_downs, -1.0), ("step-up", s.step_ups, 1.0)):
        if kind not in s.kinds:
            continue
        for h in heights:
            for d in s.ground_positions:
                word = "down" if sign < 0 else "up"
                rows.append(
                    Row(
                        f"{kind}/{100 * h:g}/{d:g}",
                        kind,
                        f"step {word} {100 * h:g} cm, {d:g} m ahead of step {s.ground_step}'s stance foot",
                        f"{word} {100 * h:g} cm @{d:g}",
                        edge=(s.ground_step, float(d), sign * float(h)),
                    )
                )
    return rows


@dataclass(frozen=True)
class Case:
    """One controller (:class:`lcw.controllers.ControllerRef`: a name or a settings file, with its ``--set``
    overrides) on one row, its walks on ``engine``."""

    controller: ControllerRef
    row: Row
    engine: SuiteEngine = field(default_factory=SuiteEngine)


def suite_cases(
    controllers: Sequence[ControllerRef], rows: Sequence[Row], engine: SuiteEngine | None = None
) -> list[Case]:
    """Every controller on every row, on ``engine`` (default lcw's), controller by controller, so that a
    process builds each context once."""
    engine = engine or SuiteEngine()
    return [Case(ref, row, engine) for ref in controllers for row in rows]


@dataclass(frozen=True)
class SuiteContext:
    """What the cases of one controller share: the walker (the controllers' model and the undisturbed plant),
    the spec, its orbit's post-impact state z* (rad, rad/s), nominal step duration (s) and speed (m/s)."""

    walker: Walker
    spec: ControllerSpec
    z: tuple[float, ...]
    step_time: float
    speed: float


@functools.cache
def suite_context(ref: ControllerRef, speed: tuple[tuple[int, float], ...] = ()) -> SuiteContext:
    """The :class:`SuiteContext` of a controller, built once per process; with ``speed`` entries, the
    controller under that speed command (:class:`lcw.rhc.SpeedSchedule`), on the first speed's orbit. Raises
    :class:`lcw.errors.LcwError` for an unknown name, a bad override or a controller that takes no speed
    command."""
    walker = load_walker()
    spec = ref.make(walker, **({"speed": SpeedSchedule(speed)} if speed else {}))
    orbit = walk_orbit(spec, walker)
    speed_now = spec.gait.speed if spec.gait is not None else spec.orbit(walker).speed
    return SuiteContext(walker, spec, tuple(float(v) for v in orbit.z), float(orbit.period), float(speed_now))


def nominal_walk(ref: ControllerRef, settings: SuiteSettings, engine: SuiteEngine | None = None) -> dict:
    """The undisturbed walk of a controller on ``engine`` (default lcw's), ``settings.steps`` steps from its
    orbit, measured as the rows are judged: JSON-ready "status", "steps_taken", "walked", "settled" (onto a
    periodic orbit, each step's post-impact state within ``tol`` of the one before from some step on),
    "section_error" (the last step's max |z_k - z*| from the orbit's post-impact state, rad and rad/s),
    "step_change" (the last max |z_k - z_{k-1}|) and "peak_torque_Nm". Not a row of the table: what the rows
    judged against the orbit (pushes, slopes, torso masses, speed changes) ask of every walk, that it keeps
    within ``tol``, this walk shows undisturbed (on lcw's engine the walk starts on its orbit and stays; on
    another engine it need not)."""
    ctx = suite_context(ref)
    engine = engine or SuiteEngine()
    o = run_disturbed(
        ctx.walker,
        ctx.spec.build,
        ctx.z,
        Disturbances(),
        steps=settings.steps,
        tol=settings.tol,
        options=settings.simulation,
        step_time=ctx.step_time,
        engine=engine.build(),
    )
    return {
        "engine": engine.name,
        "status": o.status,
        "steps_taken": o.steps_taken,
        "walked": bool(o.extra["walked"]),
        "settled": bool(o.recovered),
        "section_error": float(o.extra.get("orbit_offset", math.nan)),
        "step_change": float(o.final_error),
        "peak_torque_Nm": float(o.peak_torque),
    }


def nominal_text(label: str, nominal: dict, settings: SuiteSettings, engine: str) -> str:
    """The log line of a :func:`nominal_walk`."""
    head = f"{label} undisturbed on {engine}: "
    if not nominal["walked"]:
        return head + f"{nominal['status']} in step {nominal['steps_taken']}: every row fails with it"
    text = (
        head + f"walks {nominal['steps_taken']} steps, the last {nominal['section_error']:.2g} from the "
        f"orbit's z* and {nominal['step_change']:.2g} from the step before (tol {settings.tol:g})"
    )
    if nominal["section_error"] > settings.tol or not nominal["settled"]:
        text += (
            ": the rows judged against the orbit (pushes, slopes, torso masses, speed changes) fail with it"
        )
    return text


def run_case(case: Case, settings: SuiteSettings) -> dict:
    """Run one case (module doc); JSON-ready: "controller", "row", "kind", "engine", "passed" (None for push
    rows: the reduction compares them with the reference; None too for a speed change of a controller that
    takes no speed command), the numbers of the row, "wall_time_s"."""
    s, row = settings, case.row
    t0 = time.perf_counter()
    out: dict = {
        "controller": case.controller.name,
        "row": row.key,
        "kind": row.kind,
        "engine": case.engine.name,
    }
    engine = case.engine.build()  # one per case: its MuJoCo models are built once for all the case's walks
    if row.kind == "push":
        ctx = suite_context(case.controller)
        out.update(
            push_envelope(
                ctx.walker,
                ctx.spec.build,
                ctx.z,
                row.point,
                row.direction,
                [s.push_time(t, ctx.step_time) for t in s.push_times],
                step=s.push_step,
                steps=s.steps,
                tol=s.tol,
                torque_limit=s.torque_limit,
                resolution=s.resolution,
                max_push=s.max_push,
                stop_at_minimum=s.push_scan == "minimum",
                unlimited=s.unlimited,
                options=s.simulation,
                engine=engine,
                step_time=ctx.step_time,
            )
        )
        out["nominal_times_s"] = list(s.push_times)
        out["passed"] = None
    else:
        try:
            ctx = suite_context(case.controller, row.speed)
        except ControllerError as exc:
            if not row.speed:
                raise
            out.update(passed=None, status="no speed command", message=str(exc))
            out["wall_time_s"] = time.perf_counter() - t0
            return out
        out.update(_judged_walk(ctx, row, s, engine))
    out["wall_time_s"] = time.perf_counter() - t0
    return out


def _judged_walk(ctx: SuiteContext, row: Row, s: SuiteSettings, engine: Engine | None = None) -> dict:
    """The walk of a row other than a push envelope, and its verdict (module doc)."""
    d = row.disturbances
    d = replace(d, pushes=tuple(replace(p, time=s.push_time(p.time, ctx.step_time)) for p in d.pushes))
    if row.edge:
        k, distance, height = row.edge
        step_length = ctx.speed * ctx.step_time  # on the orbit: the stance foot of step k is k of them ahead
        d = replace(d, ground=step_edges([(int(k) * step_length + distance, height)]))
    o = run_disturbed(
        ctx.walker,
        ctx.spec.build,
        ctx.z,
        d,
        steps=s.steps,
        tol=s.tol,
        options=s.simulation,
        step_time=ctx.step_time,
        engine=engine,
    )
    walked = bool(o.extra["walked"])
    within = within_torque_limit(o.peak_torque, s.torque_limit)
    settled = bool(o.recovered)
    last_speed = o.extra.get("orbit_speed_m_per_s", math.nan)
    if row.kind in PERSISTENT:
        speed, reference, tolerance = last_speed, ctx.speed, s.speed_tolerance
    elif row.speed:
        speed, reference, tolerance = last_speed, row.speed[-1][1], s.command_tolerance
    else:
        speed, reference, tolerance = o.extra["average_speed_m_per_s"], ctx.speed, math.inf
    speed_ok = abs(speed / reference - 1.0) <= tolerance
    judged_on_orbit = row.kind in PERSISTENT or bool(row.speed)
    passed = walked and within and (settled and speed_ok if judged_on_orbit else True)
    return dict(
        passed=passed,
        status=o.status,
        steps_taken=o.steps_taken,
        peak_torque_Nm=o.peak_torque,
        within_torque_limit=within,
        speed_m_per_s=speed,
        nominal_speed_m_per_s=reference,
        settled=settled,
        speed_ok=speed_ok,
        message=o.message,
        pushes_acted=sum(p["applied"] for p in o.extra["pushes"]),
    )
