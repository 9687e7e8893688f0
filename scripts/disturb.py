#!/usr/bin/env python
"""Disturbance rejection, controllers side by side: pushes, model error, slopes, sensor noise.

    python scripts/disturb.py [--controller hzd rhc rhc-p ... (default hzd rhc)] [--set PATH=VALUE] [--scenario push|model|slope|noise|all]
                              [--json PATH] [--out DIR] [--steps N] [--torque-limit N_M]

For each controller: its periodic orbit z*, then from z* (lcw.experiments.disturbance_suite)
- push: the largest horizontal impulse (N s) on the torso or the hip, forward and backward, at mid-step,
  that the walker recovers from (bisection), with and without the torque limit;
- model: the controller's model with the torso mass off by -20% and +20%;
- slope: ground inclined by +2 (downhill) and -2 (uphill) degrees, unknown to the controller;
- noise: Gaussian noise on the measured state, sampled and held every 5 ms.
Prints a table per scenario (Markdown, README-ready), writes JSON and figures (out/disturb_*.png).
``--set`` applies to every controller given (e.g. ``--set disturbance.rate=inf`` with rhc-o rhc2-o).
Every run (a whole push bisection is one) is a case of a sweep: ``--workers N`` runs them on N local worker
processes, ``--scheduler tcp://HOST:8786`` on a Dask cluster; one row per case goes to ``--table``
(Parquet), and ``--resume`` skips the cases already there.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lcw.experiments.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    controller_ref,
    number,
    open_sweep,
    positive_float,
    positive_int,
    sweep_options,
    write_json,
)


def main(argv: list[str] | None = None) -> int:
    from lcw.analysis.disturbances import PUSH_POINTS
    from lcw.experiments.disturbance_suite import DIRECTIONS, SCENARIOS, SuiteSettings
    from lcw.model import LIMITS

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap, default=("hzd", "rhc"), multiple=True)
    ap.add_argument("--scenario", choices=(*SCENARIOS, "all"), default="all")
    ap.add_argument("--json", type=Path, help="write all outcomes as JSON here")
    ap.add_argument("--out", type=Path, default=Path("out"), help="directory of the figures (default out/)")
    ap.add_argument("--steps", type=positive_int, default=15, help="steps per run (default 15)")
    ap.add_argument("--tol", type=positive_float, default=1e-3, help="recovery tolerance on the section state")
    ap.add_argument(
        "--torque-limit", type=positive_float, default=LIMITS.u_max, help="torque limit for the pushes (N m)"
    )
    ap.add_argument("--resolution", type=positive_float, default=0.5, help="bisection resolution of the pushes (N s)")
    ap.add_argument("--max-push", type=positive_float, default=100.0, help="largest push tried (N s)")
    ap.add_argument("--points", nargs="+", choices=PUSH_POINTS, default=list(PUSH_POINTS))
    ap.add_argument("--directions", nargs="+", choices=DIRECTIONS, default=list(DIRECTIONS))
    ap.add_argument("--no-limited", action="store_true", help="skip the searches with the torque limit")
    ap.add_argument("--push-start", type=positive_float, default=2.0, help="first push tried (N s, then doubled)")
    ap.add_argument("--push-step", type=number(int, 0), default=0, help="step of the push (default 0)")
    ap.add_argument("--push-time", type=positive_float, help="time of the push in its step (s, default mid-step)")
    ap.add_argument("--example-push", type=number(float, 0.0), default=5.0, help="push of the example figure (N s)")
    ap.add_argument("--mass-error", type=number(float, 0.0, 0.9), default=0.2, help="relative torso-mass error of the model")
    ap.add_argument("--slope-deg", type=number(float, 0.0, 44.0), nargs="+", default=[2.0], help="ground slopes (deg)")
    ap.add_argument("--noise", type=number(float, 0.0), nargs=2, default=(1e-3, 1e-2), metavar=("SIGMA_Q", "SIGMA_DQ"))
    ap.add_argument("--noise-seeds", type=positive_int, default=1, help="noise: runs per level, seeds 0..N-1")
    ap.add_argument("--integrator", choices=("auto", "scipy", "compiled"), help="simulator integrator (default auto)")
    add_sweep_arguments(ap, None, "disturb.parquet in --out")
    args = ap.parse_args(argv)
    options = sweep_options(ap, args, args.out / "disturb.parquet")

    import time

    from lcw.experiments.campaign import summary
    from lcw.experiments.cases import shared_walker
    from lcw.experiments.disturbance_suite import (
        example_push,
        markdown_tables,
        orbit_line,
        suite_cases,
        suite_results,
    )
    from lcw.experiments.machine import machine_info
    from lcw.sim import SimulationOptions
    from lcw.visualization import push_bars, push_example

    walker = shared_walker()
    names = tuple(dict.fromkeys(args.controller))
    scenarios = SCENARIOS if args.scenario == "all" else (args.scenario,)
    refs = [controller_ref(ap, args, name) for name in names]
    specs = [ref.spec() for ref in refs]
    suite = SuiteSettings(
        steps=args.steps, tol=args.tol, torque_limit=args.torque_limit, resolution=args.resolution,
        max_push=args.max_push, push_start=args.push_start, points=tuple(args.points),
        directions=tuple(args.directions), limited=not args.no_limited, push_step=args.push_step,
        push_time=args.push_time, mass_error=args.mass_error, slope_deg=tuple(args.slope_deg),
        noise=tuple(args.noise), noise_seeds=args.noise_seeds,
        simulation=None if args.integrator is None else SimulationOptions(integrator=args.integrator),
    )  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    orbits, cases, results = {}, {}, {}
    for ref, spec in zip(refs, specs, strict=True):
        t0 = time.perf_counter()
        orbits[spec.name] = orbit = spec.orbit(walker)
        print(orbit_line(spec, orbit, time.perf_counter() - t0), flush=True)
        if "push" in scenarios and args.push_time is not None and args.push_time >= orbit.period:
            ap.error(f"--push-time {args.push_time:g} s is not within a step of {spec.label} (period {orbit.period:.4f} s)")
        cases[spec.name] = suite_cases(ref, orbit, scenarios, suite)
    with open_sweep(ap, options) as sweep:
        rows = sweep.run([c for name in cases for c in cases[name]])
    print(f"{summary(rows)}; table {args.table}" + (f" ({sweep.resumed} resumed)" if sweep.resumed else ""))
    start = 0
    for spec in specs:
        mine = rows[start : start + len(cases[spec.name])]
        start += len(mine)
        print(f"{spec.label}:")
        results[spec.name] = {"orbit": orbits[spec.name].as_dict(),
                              **suite_results(cases[spec.name], mine, lambda m: print(m, flush=True))}  # fmt: skip
    print()
    print(markdown_tables(results, specs, scenarios, suite))
    figures = []
    if "push" in scenarios:
        keys = [f"{p}_{d}" for p in args.points for d in args.directions]
        variants = [("", None, "")] + ([] if args.no_limited else [("_within_torque_limit", "//", f", |u| <= {args.torque_limit:g} N m")])
        largest = {
            sp.label: {k: v["largest_recovered_Ns"] for k, v in results[sp.name]["push"].items()} for sp in specs
        }
        figures.append(str(push_bars(largest, keys, variants, args.out / "disturb_pushes.png")))
        runs = [(sp.label, example_push(walker, sp, orbits[sp.name], args.example_push, suite)) for sp in specs]
        when = "mid-step" if args.push_time is None else f"t = {args.push_time:g} s"
        title = f"forward push of {args.example_push:g} N s on the hip at {when} of step {args.push_step}"
        figures.append(str(push_example(runs, args.torque_limit, title, args.out / "disturb_push_example.png")))
        print("figures: " + ", ".join(figures))
    if args.json:
        settings = {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()}
        write_json(args.json, {"results": results, "figures": figures, "settings": settings, "machine": machine_info()})
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
