#!/usr/bin/env python
"""Stability certificate of a closed-loop gait: Poincaré fixed point, multipliers, basin heat map.

    python scripts/analyze.py --controller hzd|rhc|default | --settings FILE [--set PATH=VALUE]
                              [--json PATH] [--png PATH] [--grid N] [--steps N] [--no-basin] [--speed V]

Finds the fixed point of the step-to-step map on the post-impact section (lcw.analysis.poincare), its Jacobian
by central differences and the eigenvalues, then scans a grid of torso perturbations (angle, rate) of the
fixed point and writes the basin as a PNG heat map. With --speed V the RHC walks the gait family's orbit at
V m/s (lcw.gait.gait_family): its fixed point and multipliers, no basin. Exit status 1 if the orbit is not
stable. The basin's runs are the cases of a sweep: --workers N runs them on N local worker processes,
--scheduler tcp://HOST:8786 on a Dask cluster; one row per run goes to --table (Parquet), --resume skips
those there.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from lcw.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    controller_names,
    controller_ref,
    controller_spec,
    open_sweep,
    positive_float,
    positive_int,
    sweep_options,
    write_json,
)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap)
    ap.add_argument("--json", type=Path, help="write the certificate and the basin as JSON here")
    ap.add_argument("--png", type=Path, help="basin heat map (default out/basin_<controller>.png)")
    ap.add_argument("--grid", type=positive_int, default=9, help="grid points per axis (default 9)")
    ap.add_argument(
        "--offset-range", type=positive_float, default=0.1, help="torso angle perturbations in +/- this (rad)"
    )
    ap.add_argument(
        "--rate-range", type=positive_float, default=0.6, help="torso rate perturbations in +/- this (rad/s)"
    )
    ap.add_argument("--steps", type=positive_int, default=15, help="steps per basin run (default 15)")
    ap.add_argument(
        "--tol", type=positive_float, default=1e-3, help="convergence: max |z - z*| <= tol (default 1e-3)"
    )
    ap.add_argument(
        "--torque-limit",
        type=positive_float,
        help="report convergence within |u| <= this (N m; default u_max)",
    )
    ap.add_argument(
        "--fd-step", type=positive_float, default=1e-5, help="central-difference step (default 1e-5)"
    )
    ap.add_argument(
        "--fixed-point-tol",
        type=positive_float,
        default=1e-9,
        help="Newton: max |P(z) - z| of the fixed point (default 1e-9)",
    )
    ap.add_argument("--no-basin", action="store_true", help="only the fixed point and multipliers")
    add_sweep_arguments(ap, "out/analyze.parquet")
    ap.add_argument(
        "--speed", type=positive_float, help="RHC: the gait family's orbit at this speed (m/s); no basin"
    )
    args = ap.parse_args(argv)
    controller_names(ap, args)
    options = sweep_options(ap, args)

    from lcw.analysis import SECTION_NAMES
    from lcw.controllers import shared_walker
    from lcw.errors import StepMapError
    from lcw.studies.grids import torso_basin
    from lcw.studies.machine import machine_info
    from lcw.sweeps import summary

    walker = shared_walker()
    if args.speed is not None:
        from lcw.rhc import SpeedSchedule

        ref = None
        spec = controller_spec(ap, args, walker, speed=SpeedSchedule.constant(args.speed))
        m = spec.family.member_at(args.speed)
        print(f"gait family {spec.family.describe_range()}; the orbit at {args.speed:g} m/s:")
        print(spec.gait.summary())
        print(
            f"  nearest member {m.speed:.3f} m/s: cost of transport {m.cost_of_transport:.4f}, peak |u| "
            f"{m.peak_torque:.1f} N m, uncontrolled multiplier {m.unstable_multiplier:.3g}"
        )
    else:
        ref = controller_ref(ap, args)
        spec = ref.spec()
    print(f"{spec.label}: searching the fixed point of the step-to-step map ...", flush=True)
    t0 = time.perf_counter()
    try:
        orbit = spec.orbit(walker, fd_step=args.fd_step, tol=args.fixed_point_tol)
    except StepMapError as exc:
        print(f"analyze.py: no periodic orbit near the guess: {exc}", file=sys.stderr)
        return 1
    t_fp = time.perf_counter() - t0
    print(
        "  fixed point z* = "
        f"({', '.join(f'{n} {v:.6f}' for n, v in zip(SECTION_NAMES, orbit.z, strict=True))})"
    )
    print(
        f"  residual max|P(z*) - z*| = {orbit.residual:.2e}   ({orbit.map_evaluations} one-step simulations, "
        f"{t_fp:.1f} s)"
    )
    print(
        f"  period {orbit.period:.4f} s, step length {orbit.step_length:.4f} m, speed {orbit.speed:.4f} m/s"
    )
    print(
        f"  peak |u| = ({orbit.peak_torque[0]:.1f}, {orbit.peak_torque[1]:.1f}) N m, min F_n = "
        f"{orbit.min_normal_force:.1f} N, max |F_t/F_n| = {orbit.max_friction_ratio:.3f}"
    )
    mods = ", ".join(f"{m.real:+.3g}{m.imag:+.3g}j (|.| {abs(m):.3g})" for m in orbit.multipliers)
    print(f"  Poincaré multipliers: {mods}")
    print(f"  dominant |lambda| = {orbit.dominant:.3g} -> {'stable' if orbit.stable else 'UNSTABLE'}")
    report: dict = {
        "controller": spec.name,
        "label": spec.label,
        **orbit.as_dict(),
        "machine": machine_info(),
    }
    if spec.family is not None:
        g = spec.gait
        report["speed"] = {
            "commanded_m_per_s": args.speed,
            "step_angle": g.params.step_angle,
            "step_time": g.params.step_time,
            "final_velocities": list(g.params.final_velocities),
            "uncontrolled_multipliers": [abs(complex(v)) for v in np.linalg.eigvals(g.monodromy)],
            "family_range_m_per_s": list(spec.family.speed_range),
        }
    timing = {"fixed_point_wall_time_s": t_fp}
    if ref is not None and not args.no_basin:
        torque_limit = args.torque_limit or spec.limits.u_max
        offsets = np.linspace(-args.offset_range, args.offset_range, args.grid)
        rates = np.linspace(-args.rate_range, args.rate_range, args.grid)
        print(
            f"basin: {args.grid}x{args.grid} grid, d(q3) in +/-{args.offset_range} rad, d(dq3) in "
            f"+/-{args.rate_range} rad/s, {args.steps} steps, tol {args.tol:g} ...",
            flush=True,
        )
        t0 = time.perf_counter()
        with open_sweep(ap, options) as sweep:
            basin, rows = torso_basin(
                sweep,
                ref,
                orbit.z,
                offsets,
                rates,
                args.steps,
                tol=args.tol,
                error="section",
                settled_tol=args.tol / 10,
                torque_limit=torque_limit,
            )
        timing["basin_wall_time_s"] = time.perf_counter() - t0
        print(f"  {summary(rows)}; table {args.table}")
        b = basin.as_dict()
        report["basin"] = b
        box, box_u = b["largest_converged_box"], b["largest_converged_box_within_torque_limit"]
        print(
            f"  converged: {100 * b['converged_fraction']:.0f}% of the grid; largest all-converged box "
            f"+/-{box['offset_rad']:.3f} rad x +/-{box['rate_rad_per_s']:.3f} rad/s"
        )
        print(
            f"  converged with |u| <= {torque_limit:g} N m: "
            f"{100 * b['converged_within_torque_limit_fraction']:.0f}%; box +/-{box_u['offset_rad']:.3f} rad "
            f"x +/-{box_u['rate_rad_per_s']:.3f} rad/s"
        )
        failures = sorted({s for s in basin.status.ravel() if s != "walking"})
        if failures:
            print(f"  failure modes: {', '.join(failures)}")
        from lcw.visualization import plot_basin

        png = args.png or Path("out") / f"basin_{spec.name}.png"
        png.parent.mkdir(parents=True, exist_ok=True)
        plot_basin(basin, str(png), f"{spec.label}: basin of torso perturbations ({args.steps} steps)")
        report["basin_png"] = str(png)
        print(f"  heat map: {png}")
    report["timing"] = timing
    if args.json:
        write_json(args.json, report)
        print(f"wrote {args.json}")
    return 0 if orbit.stable else 1


if __name__ == "__main__":
    sys.exit(main())
