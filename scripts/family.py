#!/usr/bin/env python
"""The gait family over walking speed: build it (or load it from the cache), check every member by the full
simulator, plot cost of transport, peak torque and the uncontrolled step map's unstable multiplier against
speed, and optionally the RHC's orbit at a few speeds and a few speed changes walked.

    python scripts/family.py --png docs/gait_family.png --rhc 0.4,0.6,0.8,1.0,1.2,1.4 \\
                             --changes 0.6:1.0,1.0:0.8

Exit status 1 if a member fails its check (not a fixed point of the full simulator to 1e-6, or not physical).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from lcw.cli import add_controller_arguments, controller_names, number, write_json


def _speeds(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma-separated list of speeds (m/s)") from None
    if not values or not all(v > 0 for v in values):
        raise argparse.ArgumentTypeError(f"{text!r}: speeds must be > 0 m/s")
    return values


def _changes(text: str) -> list[tuple[float, float]]:
    try:
        pairs = [tuple(float(v) for v in item.split(":")) for item in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not FROM:TO,... (m/s)") from None
    if not all(len(p) == 2 and p[0] > 0 and p[1] > 0 for p in pairs):
        raise argparse.ArgumentTypeError(f"{text!r} is not FROM:TO,... with speeds > 0 m/s")
    return pairs  # type: ignore[return-value]


def _reach(text: str) -> tuple[float, list[float]]:
    start, _, rest = text.partition(":")
    try:
        return float(start), _speeds(rest)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not FROM:V,... (m/s)") from None


def _holds(text: str) -> tuple[float, ...]:
    if text.strip().lower() == "none":
        return ()
    try:
        return tuple(float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a comma-separated list of fractions, or none"
        ) from None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap)
    ap.add_argument("--png", type=Path, default=Path("out") / "gait_family.png", help="the figure")
    ap.add_argument("--json", type=Path, help="write the members, their checks and the runs here")
    ap.add_argument("--cache-dir", type=Path, help="the family's cache directory (default: the user's)")
    ap.add_argument(
        "--rhc", type=_speeds, metavar="V,...", help="the RHC's closed-loop orbit at these speeds"
    )
    ap.add_argument("--changes", type=_changes, metavar="A:B,...", help="walk these speed changes (m/s)")
    ap.add_argument(
        "--settle-steps",
        type=number(int, 1, 1000),
        default=10,
        metavar="N",
        help="with --changes: steps walked at the second speed",
    )
    ap.add_argument(
        "--reach",
        type=_reach,
        metavar="FROM:V,...",
        help="one step's reach: from the orbit at FROM, the first decision aiming at each V (m/s)",
    )
    ap.add_argument(
        "--reach-step-times",
        type=_speeds,
        default=[],
        metavar="T,...",
        help="with --reach: step times tried besides each orbit's own (s)",
    )
    ap.add_argument(
        "--max-speed-change",
        type=number(float, 0.0),
        metavar="M/S",
        help="with --changes: largest change of the speed aimed at per step (default lcw.rhc.SpeedRamp's)",
    )
    ap.add_argument(
        "--step-time-holds",
        type=_holds,
        metavar="H,...|none",
        help="with --changes: the step times a step of a change may hold towards the previous step's "
        "(fractions, lcw.rhc.SpeedRamp.step_time_holds; none: every step at its orbit's t_f)",
    )
    args = ap.parse_args(argv)
    controller_names(ap, args)

    from lcw.cli import controller_ref
    from lcw.errors import LcwError
    from lcw.gait import gait_family
    from lcw.model import load_walker
    from lcw.studies.machine import machine_info
    from lcw.studies.speed import member_checks, rhc_orbits, speed_changes, step_reach
    from lcw.visualization import plot_gait_family

    ref = controller_ref(ap, args, check=False)
    walker = load_walker()
    t0 = time.perf_counter()
    try:
        family = gait_family(
            walker,
            cache_dir=args.cache_dir,
            progress=lambda m: print(f"  member {m.speed:.3f} m/s", flush=True),
        )
    except LcwError as exc:
        print(f"family.py: {exc}", file=sys.stderr)
        return 2
    print(
        f"gait family: {len(family.members)} orbits, {family.describe_range()} "
        f"({time.perf_counter() - t0:.1f} s)"
    )
    print(family.table())
    checks = member_checks(walker, family)
    lim, mg = family.settings.limits, family.settings.margins
    bad = [
        c
        for c in checks
        if c["simulated"] != "walking"
        or c["fixed_point_error"] > 1e-6
        or c["simulated_peak_torque"] > lim.u_max
        or c["max_friction_ratio"] > lim.mu
        or c["impulse_friction_ratio"] > lim.mu
    ]
    worst = max((c.get("fixed_point_error", float("inf")) for c in checks), default=float("nan"))
    print(
        f"full simulator: largest fixed-point error {worst:.1e}; largest peak |u| "
        f"{max(c.get('simulated_peak_torque', 0.0) for c in checks):.1f} N m, largest stance friction "
        f"{max(c.get('max_friction_ratio', 0.0) for c in checks):.3f}, largest impulse friction "
        f"{max(c.get('impulse_friction_ratio', 0.0) for c in checks):.3f}; {len(bad)} failing"
    )
    args.png.parent.mkdir(parents=True, exist_ok=True)
    v = [c["speed"] for c in checks]
    plot_gait_family(
        v,
        [
            ("cost of transport", [c["cost_of_transport"] for c in checks], ""),
            ("peak |u|", [c["peak_torque"] for c in checks], "N m"),
            ("unstable multiplier", [c["unstable_multiplier"] for c in checks], ""),
        ],
        args.png,
        "Gait family: least cost of transport with correction torque <= "
        f"{family.settings.max_correction_torque:g} N m",
        limits=[(1, lim.u_max - mg.torque, "u_max - margin")],
    )
    print(f"figure: {args.png}")
    report: dict = {"settings": repr(family.settings), "members": checks, "machine": machine_info()}
    try:
        if args.rhc:
            print(
                f"{'v (m/s)':>8} {'period (s)':>10} {'step (m)':>9} {'peak |u|':>9} {'CoT':>7} "
                f"{'RHC |lam|':>10}"
            )
            report["rhc"] = rhc_orbits(
                walker,
                family,
                args.rhc,
                ref,
                progress=lambda r: print(
                    f"{r['speed']:8.3f} {r['period']:10.4f} {r['step_length']:9.4f} {r['peak_torque']:9.1f} "
                    f"{r['cost_of_transport'] if r['cost_of_transport'] is not None else float('nan'):7.4f} "
                    f"{r['dominant_multiplier']:10.2g}",
                    flush=True,
                ),
            )
        if args.changes:
            from lcw.rhc import SpeedRamp

            fields = {"step_time_holds": args.step_time_holds, "max_change": args.max_speed_change}
            if args.max_speed_change is not None:
                fields["resolution"] = min(SpeedRamp.resolution, args.max_speed_change)
            ramp = SpeedRamp(**{k: v for k, v in fields.items() if v is not None})
            report["changes"] = speed_changes(
                walker,
                family,
                args.changes,
                ref,
                ramp=ramp,
                settle_steps=args.settle_steps,
                progress=lambda r: print(
                    f"  {r['from']:g} -> {r['to']:g} m/s: {r['status']}, settled in {r['settle_steps']} "
                    f"steps, aiming at {', '.join(f'{p:.3f}' for p in r['planned'][:8])} in "
                    f"{', '.join(f'{t:.3f}' for t in r['step_times'][:8])} s; "
                    f"peak |u| {r['peak_torque']:.1f} N m, friction {r['max_friction_ratio']:.3f}, "
                    f"largest torso error {r['max_torso_error']:.1e}",
                    flush=True,
                ),
            )
        if args.reach:
            start, speeds = args.reach
            print(
                f"one step from the {start:g} m/s orbit: {'V (m/s)':>8} {'t_f (s)':>8} {'step (s)':>9} "
                f"{'error':>8} {'peak |u|':>9}"
            )
            report["reach"] = reach = step_reach(
                walker,
                family,
                start,
                speeds,
                args.reach_step_times,
                ref,
            )
            for r in reach:
                error = "failed" if r["failed"] else f"{r['predicted_error']:8.1e}"
                print(
                    f"{'':27}{r['speed']:8.3f} {r['orbit_step_time']:8.3f} {r['step_time']:9.3f} {error:>8} "
                    f"{r['peak_torque']:9.1f}"
                )
    except LcwError as exc:
        ap.error(str(exc))
    if args.json:
        write_json(args.json, report)
        print(f"wrote {args.json}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
