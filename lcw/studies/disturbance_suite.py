"""The disturbance suite of ``scripts/disturb.py``: pushes, model error, slopes and sensor noise for one
controller from its periodic orbit (:mod:`lcw.analysis.disturbances`), and the Markdown tables of several.

For each controller: its orbit z* (:meth:`lcw.controllers.ControllerSpec.orbit`), then from z*
- push: the largest horizontal impulse (N s) on the torso or the hip, forward and backward, at mid-step,
  that the walker recovers from (bisection), with and without the torque limit;
- model: the controller's model with the torso mass off by -``mass_error`` and +``mass_error``;
- slope: ground inclined by + (downhill) and - (uphill) each of ``slope_deg``, unknown to the controller;
- noise: Gaussian noise on the measured state, sampled and held every 5 ms, at 1x and 3x ``noise``.

Each run (a whole push bisection counts as one) is a case of :mod:`lcw.studies.disturbance_cases`:
:func:`suite_cases` lists them, a sweep (:mod:`lcw.sweeps.campaign`) runs them, in this process or on
Dask, and :func:`suite_results` turns their rows into the outcomes by scenario.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TypedDict

from lcw.analysis import disturbances as dist
from lcw.analysis import recovery
from lcw.analysis.poincare import PeriodicOrbit
from lcw.controllers import ControllerRef, ControllerSpec, shared_walker
from lcw.errors import SweepError
from lcw.model.parameters import LIMITS
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions, SimulationResult
from lcw.studies import disturbance_cases as dc
from lcw.sweeps import FAULTS, Sweep, SweepOptions

SCENARIOS = ("push", "model", "slope", "noise")
DIRECTIONS = ("forward", "backward")


@dataclass(frozen=True)
class SuiteSettings:
    """What the suite runs (module doc); units: s, N s, N m, rad, rad/s, deg."""

    steps: int = 15
    tol: float = 1e-3
    torque_limit: float = LIMITS.u_max
    resolution: float = 0.5
    max_push: float = 100.0
    push_start: float = 2.0
    points: tuple[str, ...] = dist.PUSH_POINTS
    directions: tuple[str, ...] = DIRECTIONS
    limited: bool = True
    push_step: int = 0
    push_time: float | None = None
    mass_error: float = 0.2
    slope_deg: tuple[float, ...] = (2.0,)
    noise: tuple[float, float] = (1e-3, 1e-2)
    noise_seeds: int = 1
    simulation: SimulationOptions | None = None

    def push_instant(self, orbit: PeriodicOrbit) -> float:
        """The push time in its step: ``push_time``, or mid-step (half the orbit's period)."""
        return 0.5 * orbit.period if self.push_time is None else self.push_time


def _outcome(o: dict) -> str:
    if o["recovered"]:
        return f"recovers in {o['steps_to_recover']} steps, peak {o['peak_torque_Nm']:.0f} N m"
    return f"**{o['status']}** (step {o['steps_taken']}), peak {o['peak_torque_Nm']:.0f} N m"


class _Run(TypedDict):
    """The fields of every case of one controller (:class:`lcw.studies.disturbance_cases.PushSearch` etc.)."""

    controller: ControllerRef
    centre: tuple[float, ...]
    steps: int
    integrator: str | None


class _Search(TypedDict):
    """The fields of every push search (:class:`lcw.studies.disturbance_cases.PushSearch`)."""

    step: int
    time: float
    tol: float
    resolution: float
    start: float
    max_impulse: float


def suite_cases(ref: ControllerRef, orbit: PeriodicOrbit, scenarios: Sequence[str], s: SuiteSettings) -> list:
    """The cases of the suite for one controller from its orbit (module doc), in the order of its tables."""
    run: _Run = {"controller": ref, "centre": tuple(orbit.z), "steps": s.steps, "integrator": _integrator(s)}
    cases: list = []
    if "push" in scenarios:
        search: _Search = {
            "step": s.push_step,
            "time": s.push_instant(orbit),
            "tol": s.tol,
            "resolution": s.resolution,
            "start": s.push_start,
            "max_impulse": s.max_push,
        }
        for point in s.points:
            for word in s.directions:
                for limit in (None, s.torque_limit) if s.limited else (None,):
                    cases.append(
                        dc.PushSearch(**run, **search, point=point, direction=word, torque_limit=limit)
                    )
    if "model" in scenarios:
        for f in (1.0 - s.mass_error, 1.0 + s.mass_error):
            cases.append(dc.ModelError(**run, mass_factor=f, tol=s.tol))
    if "slope" in scenarios:
        for deg, sign in ((d, sg) for d in s.slope_deg for sg in (1.0, -1.0)):
            cases.append(dc.Slope(**run, slope=sign * math.radians(deg), tol=s.tol))
    if "noise" in scenarios:
        for scale, seed in ((sc, sd) for sc in (1.0, 3.0) for sd in range(s.noise_seeds)):
            cases.append(
                dc.Noise(**run, sigma_q=scale * s.noise[0], sigma_dq=scale * s.noise[1], noise_seed=seed)
            )
    return cases


def _integrator(s: SuiteSettings) -> str | None:
    """The integrator of ``s.simulation`` (a case carries only its name)."""
    if s.simulation is None:
        return None
    if s.simulation != SimulationOptions(integrator=s.simulation.integrator):
        raise SweepError("the disturbance suite's simulation options can set only the integrator")
    return s.simulation.integrator


def _fault_outcome(row: dict) -> dict:
    """The outcome entry of a case without a result."""
    return {
        "scenario": f"{row['kind']} case: {row['status']}",
        "recovered": False,
        "status": row["status"],
        "steps_taken": 0,
        "steps_to_recover": -1,
        "peak_torque_Nm": math.nan,
        "final_error": math.nan,
        "max_section_error": math.nan,
        "message": row["fault"],
    }


def suite_results(cases: Sequence, rows: Sequence[dict], log: Callable[[str], None]) -> dict:
    """The outcomes of one controller's :func:`suite_cases` from their rows, JSON-ready, by scenario (and the
    log lines of each)."""
    res: dict = {}
    for case, row in zip(cases, rows, strict=True):
        faulty = row["status"] in FAULTS
        if isinstance(case, dc.PushSearch):
            key = f"{case.point}_{case.direction}" + (
                "" if case.torque_limit is None else "_within_torque_limit"
            )
            res.setdefault("push", {})[key] = {
                "largest_recovered_Ns": math.nan if faulty else row["largest_recovered_Ns"],
                "at_largest": dc.outcome_of(case, row, "at_largest."),
                "smallest_failure": dc.outcome_of(case, row, "smallest_failure."),
                "wall_time_s": row["wall_time_s"],
                **({"fault": row["fault"]} if faulty else {}),
            }
            lim = "any torque" if case.torque_limit is None else f"|u| <= {case.torque_limit:g} N m"
            head = f"  push on the {case.point}, {case.direction}, {lim}: "
            if faulty:
                log(head + f"{row['status']}: {row['fault']}")
                continue
            fail = res["push"][key]["smallest_failure"]
            why = (
                f"fails above: {fail['status']}, peak {fail['peak_torque_Nm']:.0f} N m"
                if fail
                else "no failure found"
            )
            log(head + f"largest recovered {row['largest_recovered_Ns']:.2f} N s ({why})")
            continue
        scenario = {dc.ModelError: "model", dc.Slope: "slope", dc.Noise: "noise"}[type(case)]
        o = _fault_outcome(row) if faulty else dc.outcome_of(case, row)
        assert o is not None  # a case that ran has its outcome
        res.setdefault(scenario, []).append(o)
        if faulty:
            log(f"  {o['scenario']}: {o['message']}")
        elif scenario == "model":
            log(
                f"  {o['scenario']}: {_outcome(o)}; orbit moves by {o.get('orbit_offset', math.nan):.3f}, "
                f"speed {o.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
            )
        elif scenario == "slope":
            log(
                f"  {o['scenario']}: {_outcome(o)}; speed {o.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
                + ("" if o["recovered"] else f" ({o['message']})")
            )
        else:
            log(
                f"  {o['scenario']}: {'walks' if o['recovered'] else o['status']} {o['steps_taken']} steps, "
                f"peak {o['peak_torque_Nm']:.0f} N m, section error max {o['max_section_error']:.3f}, rms "
                f"{o['rms_section_error']:.3f}"
            )
    return res


def orbit_line(spec: ControllerSpec, orbit: PeriodicOrbit, seconds: float) -> str:
    """The log line of a controller's orbit."""
    return (
        f"{spec.label}: orbit period {orbit.period:.4f} s, speed {orbit.speed:.4f} m/s, dominant multiplier "
        f"{orbit.dominant:.3g}, peak |u| {orbit.peak_torque.max():.1f} N m ({seconds:.0f} s)"
    )


def run_suite(
    walker: Walker,
    spec: ControllerSpec,
    scenarios: Sequence[str],
    s: SuiteSettings,
    log: Callable[[str], None],
    sweep: Sweep | None = None,
) -> tuple[PeriodicOrbit, dict]:
    """The orbit of ``spec`` and the outcomes of each scenario (module doc), JSON-ready; the cases run on
    ``sweep`` (default: in this process). ``walker`` must be the packaged walker (the cases run on it)."""
    if walker.params != shared_walker().params:
        raise SweepError("the disturbance suite runs on the packaged walker (lcw.load_walker())")
    t0 = time.perf_counter()
    orbit = spec.orbit(walker)
    log(orbit_line(spec, orbit, time.perf_counter() - t0))
    cases = suite_cases(ControllerRef.of(spec), orbit, scenarios, s)
    if sweep is None:
        with Sweep(SweepOptions(progress=False)) as own:
            rows = own.run(cases)
    else:
        rows = sweep.run(cases)
    return orbit, {"orbit": orbit.as_dict(), **suite_results(cases, rows, log)}


def example_push(
    walker: Walker, spec: ControllerSpec, orbit: PeriodicOrbit, impulse: float, s: SuiteSettings
) -> SimulationResult:
    """The whole run after a forward hip push of ``impulse`` N s (for the example figure)."""
    push = dist.Push("hip", impulse, step=s.push_step, time=s.push_instant(orbit))
    o = recovery.run_push(
        walker,
        spec.build,
        orbit.z,
        push,
        steps=s.steps,
        tol=s.tol,
        settled_fraction=0.0,
        options=s.simulation,
    )
    assert o.result is not None  # run_push keeps its run
    return o.result


def markdown_tables(
    results: dict, specs: Sequence[ControllerSpec], scenarios: Sequence[str], s: SuiteSettings
) -> str:
    """The README-ready tables of the suite, one per scenario, a column per controller."""
    out = []
    header = "| scenario | " + " | ".join(sp.label for sp in specs) + " |"
    sep = "|---" * (len(specs) + 1) + "|"
    if "push" in scenarios:
        out += [
            "Largest push recovered (N s, horizontal impulse at mid-step; in parentheses: with |u| <= "
            f"{s.torque_limit:g} N m)",
            "",
            header,
            sep,
        ]
        for point in s.points:
            for word in s.directions:
                cells = []
                for sp in specs:
                    r = results[sp.name]["push"]
                    lim = r.get(f"{point}_{word}_within_torque_limit")
                    cells.append(
                        f"{r[f'{point}_{word}']['largest_recovered_Ns']:.1f} "
                        + ("" if lim is None else f"({lim['largest_recovered_Ns']:.1f})")
                    )
                out.append(f"| {point}, {word} | " + " | ".join(cells) + " |")
        out.append("")
    for key in ("model", "slope", "noise"):
        if key not in scenarios:
            continue
        out += [header, sep]
        for i in range(len(results[specs[0].name][key])):
            cells = []
            for sp in specs:
                d = results[sp.name][key][i]
                if key == "noise":
                    err = d["max_section_error"]
                    what = (
                        f"walks, error max {err:.3f}"
                        if d["recovered"]
                        else f"**{d['status']}** (step {d['steps_taken']})"
                    )
                    cells.append(f"{what}, peak {d['peak_torque_Nm']:.0f} N m")
                elif d["recovered"]:
                    cells.append(
                        f"new orbit in {d['steps_to_recover']} steps, "
                        f"{d.get('orbit_speed_m_per_s', 0):.2f} m/s, peak {d['peak_torque_Nm']:.0f} N m"
                    )
                else:
                    cells.append(
                        f"**{d['status']}** (step {d['steps_taken']}), peak {d['peak_torque_Nm']:.0f} N m"
                    )
            out.append(f"| {results[specs[0].name][key][i]['scenario']} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
