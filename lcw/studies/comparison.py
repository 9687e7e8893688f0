"""The comparison of ``scripts/disturb.py --suite``: controllers side by side under the disturbances of the
goals, as a list of independent cases (one controller x one disturbance row, with its bisection,
:func:`run_case`) and a reduction of their results into the table, the pass counts and the figure
(:mod:`lcw.studies.comparison_table`).

The rows (:func:`suite_rows`), every walk from the controller's orbit (:func:`lcw.walks.walk_orbit`):

- **push**: a horizontal impulse on the hip or the torso, forward or backward, at 0.1, 0.4 and 0.7 s after the
  actual start of step 1 (for a controller whose nominal step T is shorter than 0.8 s the times are scaled by
  T / 0.8 s): the largest impulse (N s) after which the walker is back within ``tol`` of the orbit, every step
  physical, with a peak |u| <= 150 N m, by bisection to ``resolution``; with ``unlimited``, also the largest
  recovered at any torque. A push row passes when it reaches the reference controller's (the HZD's) impulse;
- **slope** (-3..+3 deg) and **plant torso mass** (8..12 kg against the controller's 10 kg model), unknown to
  the controller: pass when the walker walks ``steps`` steps within 150 N m and settles onto a periodic orbit
  (max |z_{k+1} - z_k| <= ``tol`` from some step to the end) whose speed is within 15 % of the nominal
  orbit's;
- **noise** (1e-3 rad / 1e-2 rad/s and 3e-3 / 3e-2, drawn every 5 ms and held, seeds 0..4): pass when it walks
  ``steps`` steps within 150 N m;
- **mixture**: a slope of 1 deg, the plant's torso mass off by 8 %, noise 1e-3 / 1e-2 and a 3 N s push at
  0.4 s of step 1, all at once, in the sign combinations of :data:`MIXTURES`: pass as noise.

A case is a function of (controller name, its ``--set`` overrides, row, settings) alone: it builds its walker,
controller and orbit (once per process, :func:`suite_context`), so the cases can run in any order and in any
process; their results are small JSON-ready dicts.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

from lcw.analysis.disturbances import PUSH_POINTS, Disturbances, Push, SensorNoise
from lcw.analysis.recovery import largest_push, run_disturbed
from lcw.controllers import DEFAULT_CONTROLLER, ControllerRef, ControllerSpec
from lcw.errors import DisturbanceError
from lcw.model.parameters import LIMITS, within_torque_limit
from lcw.model.walker import Walker, load_walker
from lcw.sim import SimulationOptions
from lcw.walks import walk_orbit

KINDS = ("push", "slope", "mass", "noise", "mixture")
"""The row sets of the suite."""

DIRECTIONS = {"forward": 1.0, "backward": -1.0}
SHORT = {"forward": "fwd", "backward": "back"}


@dataclass(frozen=True)
class Mixture:
    """The signs of one mixture row: slope (+1 downhill), plant torso mass (+1 heavier), the push's point and
    direction (+1 forward)."""

    slope: int
    mass: int
    point: str
    direction: int


MIXTURES = (Mixture(+1, +1, "hip", +1), Mixture(-1, -1, "torso", -1), Mixture(+1, -1, "torso", +1))
"""Downhill with a heavier torso and a forward push on the hip; uphill, lighter, backward on the torso;
downhill, lighter, forward on the torso."""


def suite_controllers() -> tuple[str, ...]:
    """The default columns: the HZD, ``rhc``, the ablation ``rhc-p`` (the push profile,
    :func:`lcw.controllers.ablations`) and the registry's default controller (once)."""
    return tuple(dict.fromkeys(("hzd", "rhc", "rhc-p", DEFAULT_CONTROLLER)))


def column_label(name: str) -> str:
    """A controller's column label: its name (the registry's default is named so)."""
    return name


@dataclass(frozen=True)
class SuiteSettings:
    """What the suite runs (module doc).

    Attributes:
        kinds: the row sets, of :data:`KINDS`.
        steps: steps per walk (pushes: at most; a recovered push stops once back on the orbit), >= 2.
        tol: recovery tolerance on the section state (rad, rad/s), > 0.
        torque_limit: the peak |u| of a passed case (N m), > 0.
        speed_tolerance: relative speed change of a passed slope or mass row, > 0.
        push_points: the points pushed, of :data:`lcw.analysis.disturbances.PUSH_POINTS`.
        push_directions: "forward", "backward".
        push_times: the push instants (s after the start of ``push_step``, for a nominal step of
            ``reference_step`` s, scaled down for shorter steps).
        push_step: the step pushed; reference_step: the nominal step duration of ``push_times`` (s).
        resolution: the bisection's resolution (N s); push_start, max_push: its first and largest impulse
            (N s).
        unlimited: also search without the torque limit.
        slopes_deg: the slopes (deg, + downhill); torso_masses: the plant's torso masses (kg).
        noise_levels: (rad, rad/s) pairs; seeds: noise seeds 0..seeds-1 per level.
        mixtures: sign combinations; mixture_slope_deg (deg), mixture_mass (relative), mixture_noise (rad,
            rad/s), mixture_push (N s) at mixture_push_time (s): their magnitudes.
        simulation: simulator options (None: the defaults).
    """

    kinds: tuple[str, ...] = KINDS
    steps: int = 30
    tol: float = 1e-3
    torque_limit: float = LIMITS.u_max
    speed_tolerance: float = 0.15
    push_points: tuple[str, ...] = ("hip", "torso")
    push_directions: tuple[str, ...] = ("forward", "backward")
    push_times: tuple[float, ...] = (0.1, 0.4, 0.7)
    push_step: int = 1
    reference_step: float = 0.8
    resolution: float = 0.5
    push_start: float = 2.0
    max_push: float = 100.0
    unlimited: bool = False
    slopes_deg: tuple[float, ...] = (-3.0, -2.0, -1.0, 1.0, 2.0, 3.0)
    torso_masses: tuple[float, ...] = (8.0, 9.0, 11.0, 12.0)
    noise_levels: tuple[tuple[float, float], ...] = ((1e-3, 1e-2), (3e-3, 3e-2))
    seeds: int = 5
    mixtures: tuple[Mixture, ...] = MIXTURES
    mixture_slope_deg: float = 1.0
    mixture_mass: float = 0.08
    mixture_noise: tuple[float, float] = (1e-3, 1e-2)
    mixture_push: float = 3.0
    mixture_push_time: float = 0.4
    simulation: SimulationOptions | None = None

    def __post_init__(self) -> None:
        bad = [k for k in self.kinds if k not in KINDS]
        checks = {
            "kinds": not bad,
            "steps": isinstance(self.steps, int) and self.steps >= 2,
            "push_points": all(p in PUSH_POINTS for p in self.push_points),
            "push_directions": all(d in DIRECTIONS for d in self.push_directions),
            "push_times": all(math.isfinite(t) and 0.0 < t <= self.reference_step for t in self.push_times),
            "seeds": isinstance(self.seeds, int) and self.seeds >= 1,
        }
        for name in (
            "tol",
            "torque_limit",
            "speed_tolerance",
            "reference_step",
            "resolution",
            "push_start",
            "max_push",
            "mixture_push",
            "mixture_push_time",
        ):
            checks[name] = math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0
        for name, ok in checks.items():
            if not ok:
                raise DisturbanceError(
                    f"SuiteSettings.{name} is out of range (module doc): {getattr(self, name)!r}", name
                )

    def push_time(self, nominal: float, step_time: float) -> float:
        """The push time (s) for a controller whose nominal step lasts ``step_time`` s: ``nominal`` scaled by
        min(1, step_time / reference_step)."""
        return nominal * min(1.0, step_time / self.reference_step)


@dataclass(frozen=True)
class Row:
    """One disturbance row: ``key`` (unique), ``kind`` (of :data:`KINDS`), ``label`` (the table's), ``short``
    (the figure's); a push row's ``point``, ``direction`` (+1 forward) and nominal ``time`` (s); the others'
    ``disturbances`` (their pushes at nominal times)."""

    key: str
    kind: str
    label: str
    short: str
    point: str = ""
    direction: float = 0.0
    time: float = 0.0
    disturbances: Disturbances = field(default_factory=Disturbances)


def suite_rows(settings: SuiteSettings, model_torso_mass: float) -> list[Row]:
    """The rows of ``settings.kinds`` (module doc); ``model_torso_mass`` (kg) is the controllers' model's (the
    mixtures' torso mass is off by ``mixture_mass`` of it)."""
    s = settings
    rows: list[Row] = []
    if "push" in s.kinds:
        for point in s.push_points:
            for word in s.push_directions:
                for t in s.push_times:
                    rows.append(
                        Row(
                            f"push/{point}/{word}/{t:g}",
                            "push",
                            f"push {point} {word} at {t:g} s",
                            f"{point} {SHORT[word]} {t:g} s",
                            point,
                            DIRECTIONS[word],
                            t,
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
    return rows


@dataclass(frozen=True)
class Case:
    """One controller (:class:`lcw.controllers.ControllerRef`: a name or a settings file, with its ``--set``
    overrides) on one row."""

    controller: ControllerRef
    row: Row


def suite_cases(controllers: Sequence[ControllerRef], rows: Sequence[Row]) -> list[Case]:
    """Every controller on every row (controller by controller, so that a process builds each context
    once)."""
    return [Case(ref, row) for ref in controllers for row in rows]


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
def suite_context(ref: ControllerRef) -> SuiteContext:
    """The :class:`SuiteContext` of a controller, built once per process (raises :class:`lcw.errors.LcwError`
    for an unknown name or a bad override)."""
    walker = load_walker()
    spec = ref.make(walker)
    orbit = walk_orbit(spec, walker)
    speed = spec.gait.speed if spec.gait is not None else spec.orbit(walker).speed
    return SuiteContext(walker, spec, tuple(float(v) for v in orbit.z), float(orbit.period), float(speed))


def run_case(case: Case, settings: SuiteSettings) -> dict:
    """Run one case (module doc); JSON-ready: "controller", "row", "kind", "passed" (None for push rows: the
    reduction compares them with the reference), the numbers of the row, "wall_time_s"."""
    ctx = suite_context(case.controller)
    s, row = settings, case.row
    t0 = time.perf_counter()
    out: dict = {"controller": case.controller.name, "row": row.key, "kind": row.kind}
    if row.kind == "push":
        when = s.push_time(row.time, ctx.step_time)
        memo: dict = {}
        searches = [("value_Ns", s.torque_limit)] + ([("unlimited_Ns", None)] if s.unlimited else [])
        for key, limit in searches:
            mag, best, fail = largest_push(
                ctx.walker,
                ctx.spec.build,
                ctx.z,
                row.point,
                row.direction,
                step=s.push_step,
                time=when,
                steps=s.steps,
                tol=s.tol,
                torque_limit=limit,
                resolution=s.resolution,
                start=s.push_start,
                max_impulse=s.max_push,
                options=s.simulation,
                memo=memo,
            )
            out[key] = mag
            if limit is not None:
                out.update(
                    time_s=when,
                    peak_torque_Nm=best.peak_torque if best else math.nan,
                    steps_to_recover=best.steps_to_recover if best else -1,
                    fails_above=None if fail is None else f"{fail.status}, peak {fail.peak_torque:.0f} N m",
                )
        out["passed"] = None
        out["runs"] = len(memo)
    else:
        d = row.disturbances
        d = replace(d, pushes=tuple(replace(p, time=s.push_time(p.time, ctx.step_time)) for p in d.pushes))
        o = run_disturbed(
            ctx.walker, ctx.spec.build, ctx.z, d, steps=s.steps, tol=s.tol, options=s.simulation
        )
        walked = bool(o.extra["walked"])
        within = within_torque_limit(o.peak_torque, s.torque_limit)
        persistent = row.kind in ("slope", "mass")
        speed = (
            o.extra.get("orbit_speed_m_per_s", math.nan) if persistent else o.extra["average_speed_m_per_s"]
        )
        speed_ok = abs(speed / ctx.speed - 1.0) <= s.speed_tolerance
        settled = bool(o.recovered)
        passed = walked and within and (settled and speed_ok if persistent else True)
        out.update(
            passed=passed,
            status=o.status,
            steps_taken=o.steps_taken,
            peak_torque_Nm=o.peak_torque,
            within_torque_limit=within,
            speed_m_per_s=speed,
            nominal_speed_m_per_s=ctx.speed,
            settled=settled,
            speed_ok=speed_ok,
            message=o.message,
            pushes_acted=sum(p["applied"] for p in o.extra["pushes"]),
        )
    out["wall_time_s"] = time.perf_counter() - t0
    return out
