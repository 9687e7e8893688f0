#!/usr/bin/env python
"""Measure a controller's basin: walk a grid of initial torso perturbations and print converged / peak torque.

Each run starts at the orbit's post-impact state (the RHC's designed gait, or the HZD's fixed point) with the
torso angle and rate perturbed, and walks ``--steps`` steps; it converged when every step was physical and
the torso error stays <= ``--tol`` from some step on. Example (the required range, 30 steps each)::

    python scripts/basin.py --offsets -0.005 0 0.005 --rates -0.03 0 0.03 --steps 30 --json out/basin.json

Each run is a case of a sweep (lcw.sweeps.campaign): ``--workers N`` runs them on N local worker
processes, ``--scheduler tcp://HOST:8786`` on a Dask cluster; one row per run goes to ``--table`` (Parquet),
and ``--resume`` skips the runs already there.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from lcw.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    controller_names,
    controller_ref,
    number,
    open_sweep,
    positive_float,
    positive_int,
    sweep_options,
    write_json,
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_controller_arguments(p)
    p.add_argument(
        "--offsets", type=number(float, -0.5, 0.5), nargs="+", required=True, help="torso angle offsets (rad)"
    )
    p.add_argument(
        "--rates", type=number(float, -5.0, 5.0), nargs="+", required=True, help="torso rate offsets (rad/s)"
    )
    p.add_argument("--steps", type=positive_int, default=30, help="steps per run")
    p.add_argument("--tol", type=positive_float, default=1e-3, help="convergence tolerance (rad, rad/s)")
    p.add_argument(
        "--check-from", type=number(int, 0), default=10, help="report the largest error from this step on"
    )
    p.add_argument("--json", type=Path, default=None, help="write the grid here")
    add_sweep_arguments(p, "out/basin.parquet")
    args = p.parse_args(argv)
    controller_names(p, args)
    options = sweep_options(p, args)
    from lcw.controllers import shared_walker
    from lcw.studies.grids import torso_basin
    from lcw.sweeps import failures, summary
    from lcw.walks import walk_orbit

    ref = controller_ref(p, args)
    centre = walk_orbit(ref.spec(), shared_walker()).z
    with open_sweep(p, options) as sweep:
        basin, table = torso_basin(sweep, ref, centre, args.offsets, args.rates, args.steps, tol=args.tol)
    print(
        f"{'offset':>8} {'rate':>7} {'status':>10} {'conv@':>5} {'final err':>9} "
        f"{'max err >=' + str(args.check_from):>12} {'peak |u|':>8} {'fails':>9} {'wall':>6}"
    )
    rows, n_ok = [], 0
    for row in basin.cells:
        for c in row:
            after = c.errors[1 + args.check_from :]
            worst = max(after) if after else math.nan
            ok = c.converged and c.peak_torque <= basin.torque_limit
            n_ok += ok
            conv = "-" if c.converged_at is None else str(c.converged_at)
            print(
                f"{c.offset:+8.4f} {c.rate:+7.3f} {c.status:>10} {conv:>5} {c.final_error:9.1e} "
                f"{worst:12.1e} {c.peak_torque:8.1f} {c.failed_decisions:4d}/{c.decisions:<4d} "
                f"{c.wall_time:6.1f}"
            )
            rows.append({**c.as_dict(), "max_error_after": worst, "ok": bool(ok), "wall_time_s": c.wall_time})
    total = len(rows)
    print(f"{n_ok}/{total} grid points walked, physical, within {basin.torque_limit:g} N m and converged")
    print(f"{summary(table)}; table {args.table}" + (f" ({sweep.resumed} resumed)" if sweep.resumed else ""))
    for r in failures(table):
        print(f"  offset {r['offset']:+.4f} rad, rate {r['rate']:+.3f} rad/s: {r['status']}: {r['fault']}")
    if args.json is not None:
        write_json(
            args.json, {"controller": args.controller, "steps": args.steps, "tol": args.tol, "points": rows}
        )
    return 0 if n_ok == total else 1


if __name__ == "__main__":
    sys.exit(main())
