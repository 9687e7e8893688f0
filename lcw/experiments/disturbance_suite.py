"""The disturbance suite of ``scripts/disturb.py``: pushes, model error, slopes and sensor noise for one
controller from its periodic orbit (:mod:`lcw.analysis.disturbances`), and the Markdown tables of several.

For each controller: its orbit z* (:meth:`lcw.experiments.registry.ControllerSpec.orbit`), then from z*
- push: the largest horizontal impulse (N s) on the torso or the hip, forward and backward, at mid-step,
  that the walker recovers from (bisection), with and without the torque limit;
- model: the controller's model with the torso mass off by -``mass_error`` and +``mass_error``;
- slope: ground inclined by + (downhill) and - (uphill) each of ``slope_deg``, unknown to the controller;
- noise: Gaussian noise on the measured state, sampled and held every 5 ms, at 1x and 3x ``noise``.
"""

from __future__ import annotations

import math
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from lcw.analysis import disturbances as dist
from lcw.analysis import recovery
from lcw.analysis.poincare import PeriodicOrbit
from lcw.experiments.registry import ControllerSpec
from lcw.model.parameters import LIMITS
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions, SimulationResult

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


def _outcome(o: recovery.Outcome) -> str:
    if o.recovered:
        return f"recovers in {o.steps_to_recover} steps, peak {o.peak_torque:.0f} N m"
    return f"**{o.status}** (step {o.steps_taken}), peak {o.peak_torque:.0f} N m"


def push_search(walker: Walker, spec: ControllerSpec, orbit: PeriodicOrbit, s: SuiteSettings,
                log: Callable[[str], None]) -> dict:  # fmt: skip
    """The largest recovered push per point and direction, with and without the torque limit."""
    rows = {}
    t_push = s.push_instant(orbit)
    for point in s.points:
        for word in s.directions:
            direction = 1.0 if word == "forward" else -1.0
            for limit in (None, s.torque_limit) if s.limited else (None,):
                t0 = time.perf_counter()
                mag, best, fail = recovery.largest_push(
                    walker, spec.build, orbit.z, point, direction, step=s.push_step, time=t_push, steps=s.steps,
                    tol=s.tol, torque_limit=limit, resolution=s.resolution, start=s.push_start,
                    max_impulse=s.max_push, options=s.simulation,
                )  # fmt: skip
                key = f"{point}_{word}" + ("" if limit is None else "_within_torque_limit")
                rows[key] = {
                    "largest_recovered_Ns": mag,
                    "at_largest": best.as_dict() if best else None,
                    "smallest_failure": fail.as_dict() if fail else None,
                    "wall_time_s": time.perf_counter() - t0,
                }
                lim = "any torque" if limit is None else f"|u| <= {limit:g} N m"
                why = f"fails above: {fail.status}, peak {fail.peak_torque:.0f} N m" if fail else "no failure found"
                log(f"  push on the {point}, {word}, {lim}: largest recovered {mag:.2f} N s ({why})")
    return rows


def run_suite(
    walker: Walker, spec: ControllerSpec, scenarios: Sequence[str], s: SuiteSettings, log: Callable[[str], None]
) -> tuple[PeriodicOrbit, dict]:
    """The orbit of ``spec`` and the outcomes of each scenario (module doc), JSON-ready."""
    t0 = time.perf_counter()
    orbit = spec.orbit(walker)
    log(
        f"{spec.label}: orbit period {orbit.period:.4f} s, speed {orbit.speed:.4f} m/s, dominant multiplier "
        f"{orbit.dominant:.3g}, peak |u| {orbit.peak_torque.max():.1f} N m ({time.perf_counter() - t0:.0f} s)"
    )
    res: dict = {"orbit": orbit.as_dict()}
    if "push" in scenarios:
        res["push"] = push_search(walker, spec, orbit, s, log)
    if "model" in scenarios:
        res["model"] = []
        with tempfile.TemporaryDirectory(prefix="lcw_model_") as tmp:
            for f in (1.0 - s.mass_error, 1.0 + s.mass_error):
                o = recovery.run_model_error(walker, spec.build, orbit.z, f, tmp, steps=s.steps, tol=s.tol,
                                         options=s.simulation)  # fmt: skip
                res["model"].append(o.as_dict())
                log(
                    f"  {o.scenario}: {_outcome(o)}; orbit moves by {o.extra.get('orbit_offset', math.nan):.3f}, "
                    f"speed {o.extra.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
                )
    if "slope" in scenarios:
        res["slope"] = []
        for deg, sign in ((d, sg) for d in s.slope_deg for sg in (1.0, -1.0)):
            o = recovery.run_slope(spec.build, orbit.z, sign * math.radians(deg), model=walker, steps=s.steps, tol=s.tol,
                               options=s.simulation)  # fmt: skip
            res["slope"].append(o.as_dict())
            log(
                f"  {o.scenario}: {_outcome(o)}; speed {o.extra.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
                + ("" if o.recovered else f" ({o.message})")
            )
    if "noise" in scenarios:
        res["noise"] = []
        for scale, seed in ((sc, sd) for sc in (1.0, 3.0) for sd in range(s.noise_seeds)):
            o = recovery.run_noise(walker, spec.build, orbit.z, scale * s.noise[0], scale * s.noise[1], steps=s.steps,
                               seed=seed, options=s.simulation)  # fmt: skip
            res["noise"].append(o.as_dict())
            log(
                f"  {o.scenario}: {'walks' if o.recovered else o.status} {o.steps_taken} steps, peak "
                f"{o.peak_torque:.0f} N m, section error max {o.extra['max_section_error']:.3f}, rms "
                f"{o.extra['rms_section_error']:.3f}"
            )
    return orbit, res


def example_push(walker: Walker, spec: ControllerSpec, orbit: PeriodicOrbit, impulse: float,
                 s: SuiteSettings) -> SimulationResult:  # fmt: skip
    """The whole run after a forward hip push of ``impulse`` N s (for the example figure)."""
    push = dist.Push("hip", impulse, step=s.push_step, time=s.push_instant(orbit))
    o = recovery.run_push(walker, spec.build, orbit.z, push, steps=s.steps, tol=s.tol, settled_fraction=0.0,
                      options=s.simulation)  # fmt: skip
    return o.result


def markdown_tables(results: dict, specs: Sequence[ControllerSpec], scenarios: Sequence[str], s: SuiteSettings) -> str:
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
                    what = f"walks, error max {err:.3f}" if d["recovered"] else f"**{d['status']}** (step {d['steps_taken']})"
                    cells.append(f"{what}, peak {d['peak_torque_Nm']:.0f} N m")
                elif d["recovered"]:
                    cells.append(
                        f"new orbit in {d['steps_to_recover']} steps, {d.get('orbit_speed_m_per_s', 0):.2f} m/s, "
                        f"peak {d['peak_torque_Nm']:.0f} N m"
                    )
                else:
                    cells.append(f"**{d['status']}** (step {d['steps_taken']}), peak {d['peak_torque_Nm']:.0f} N m")
            out.append(f"| {results[specs[0].name][key][i]['scenario']} | " + " | ".join(cells) + " |")
        out.append("")
    return "\n".join(out)
