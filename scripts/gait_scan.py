#!/usr/bin/env python
"""Scan the designed gait over its parameters: which step angles, step times and end leg velocities have a
physical periodic orbit, at what speed and torque, and how unstable its torso is without control.

    python scripts/gait_scan.py --step-angle 0.3 0.3927 0.45 --step-time 0.7 0.8 0.9
                                [--dq1f 1.4] [--dq2f -0.98] [--workers N | --scheduler tcp://HOST:8786]
                                [--table PATH] [--resume] [--json PATH]

Every combination is one case (lcw.studies.gait_scan): lcw.gait.design_gait finds the orbit of the
uncontrolled step map and checks it (stance force, friction, impact impulse, lift-off, |u| <= u_max).
Prints a Markdown table; one row per gait goes to --table (Parquet). Exit status 1 if no gait is feasible.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from lcw.cli import add_sweep_arguments, number, open_sweep, sweep_options, write_json


def main(argv: list[str] | None = None) -> int:
    from lcw.gait import GaitParameters

    default = GaitParameters()
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--step-angle",
        type=number(float, 0.0, math.pi / 4, low_open=True),
        nargs="+",
        default=[default.step_angle],
        metavar="RAD",
        help="step angles alpha (rad, in (0, pi/4])",
    )
    ap.add_argument(
        "--step-time",
        type=number(float, 0.0, 3.0, low_open=True),
        nargs="+",
        default=[default.step_time],
        metavar="S",
        help="step times t_f (s, in (0, 3])",
    )
    ap.add_argument(
        "--dq1f",
        type=number(float, -20.0, 20.0),
        nargs="+",
        default=[default.final_velocities[0]],
        metavar="RAD_S",
        help="stance leg velocities at the step's end (rad/s)",
    )
    ap.add_argument(
        "--dq2f",
        type=number(float, -20.0, 20.0),
        nargs="+",
        default=[default.final_velocities[1]],
        metavar="RAD_S",
        help="swing leg velocities at the step's end (rad/s)",
    )
    ap.add_argument("--json", type=Path, help="write the rows as JSON here")
    add_sweep_arguments(ap, "out/gait_scan.parquet")
    args = ap.parse_args(argv)
    options = sweep_options(ap, args)

    from lcw.studies.gait_scan import gait_cases, table_lines
    from lcw.studies.machine import machine_info
    from lcw.sweeps import summary

    cases = gait_cases(args.step_angle, args.step_time, args.dq1f, args.dq2f)
    print(f"{len(cases)} gaits ...", flush=True)
    with open_sweep(ap, options) as sweep:
        rows = sweep.run(cases, unit="gait")
    print("\n".join(table_lines(rows)))
    feasible = sum(r["status"] == "feasible" for r in rows)
    print(
        f"{feasible}/{len(rows)} feasible; {summary(rows)}; table {args.table}"
        + (f" ({sweep.resumed} resumed)" if sweep.resumed else "")
    )
    if args.json:
        keep = [{k: v for k, v in r.items() if k != "case_key"} for r in rows]
        write_json(args.json, {"gaits": keep, "machine": machine_info()})
        print(f"wrote {args.json}")
    return 0 if feasible else 1


if __name__ == "__main__":
    sys.exit(main())
