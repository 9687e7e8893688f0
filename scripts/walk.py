#!/usr/bin/env python
"""Walk the three-link biped under a controller (default: the receding-horizon controller) from a perturbed
start.

The walker starts at the orbit's post-impact state with the torso angle and rate perturbed and walks
``--steps`` steps; a table row is printed per step as it completes, then a summary. Unless ``--no-viz``
the figures and the 3-D replay are written to ``--out`` (lcw.visualization). Exit status 1 if the walker
falls (or slips, or a step is otherwise not physical), 2 for bad options or impossible gait parameters.

Example::

    python scripts/walk.py --steps 20 --torso-offset 0.03 --torso-rate 0.2 --json out/walk.json
    python scripts/walk.py --settings rhc-p --set step_end.weight=0.5
    python scripts/walk.py --speed-schedule 0:0.6,8:1.0,16:0.8 --steps 24   # walking speed on command
    python scripts/walk.py --controller hzd --push hip:5:1:0.4 --slope-deg 1 --noise 1e-3 1e-2 --seed 3
    python scripts/walk.py --engine mujoco --steps 30 --control-rate 1000
    python scripts/walk.py --engine mujoco --engine-set impact_law.saturation=scale --engine-set mu=0.6
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from lcw.cli import (
    add_controller_arguments,
    add_disturbance_arguments,
    add_engine_arguments,
    check_step_time,
    controller_names,
    controller_spec,
    disturbances_from_args,
    engine_from_args,
    number,
    writable,
    write_controller_settings,
    write_json,
)
from lcw.sweeps import Progress


def parse_args(argv: list[str] | None = None) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    p = argparse.ArgumentParser(
        description=__doc__.split("\n\n")[0], formatter_class=argparse.ArgumentDefaultsHelpFormatter
    )
    p.add_argument("--steps", type=number(int, 1, 10000), default=20, help="number of steps")
    p.add_argument(
        "--torso-offset", type=number(float, -0.5, 0.5), default=0.03, help="torso angle offset (rad)"
    )
    p.add_argument(
        "--torso-rate", type=number(float, -5.0, 5.0), default=0.2, help="torso rate offset (rad/s)"
    )
    p.add_argument(
        "--step-angle",
        type=number(float, 0.0, math.pi / 4, low_open=True),
        default=math.pi / 8,
        help="RHC gait: half inter-leg angle at impact alpha (rad)",
    )
    p.add_argument(
        "--step-time",
        type=number(float, 0.0, 3.0, low_open=True),
        default=0.8,
        help="RHC gait: step duration t_f (s)",
    )
    p.add_argument(
        "--final-velocities",
        type=number(float),
        nargs=2,
        default=(1.4, -0.98),
        metavar=("DQ1F", "DQ2F"),
        help="RHC gait: leg angular velocities just before impact (rad/s); DQ1F + DQ2F > 0",
    )
    add_controller_arguments(p)
    speed = p.add_mutually_exclusive_group()
    speed.add_argument(
        "--speed",
        type=number(float, 0.0, low_open=True),
        metavar="V",
        help="RHC: walk at V m/s on the gait family's orbit (lcw.gait.gait_family; built once, then cached)",
    )
    speed.add_argument(
        "--speed-schedule",
        metavar="STEP:V,...",
        help="RHC: commanded speeds (m/s) from the given steps on, "
        "e.g. 0:0.6,8:1.0,16:0.8 (steps from 0, increasing)",
    )
    p.add_argument(
        "--max-speed-change",
        type=number(float, 0.0, 1.0, low_open=True),
        default=None,
        metavar="DV",
        help="with a speed command: largest change of the speed aimed at per step (m/s; "
        "default lcw.rhc.SpeedRamp's)",
    )
    add_disturbance_arguments(p)
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the JSON report here")
    p.add_argument(
        "--write-settings",
        type=Path,
        metavar="FILE",
        help="write the RHC's settings (after --set, --decisions) to FILE as TOML, for --settings FILE, "
        "and stop",
    )
    p.add_argument(
        "--out", type=Path, default=Path("out"), metavar="DIR", help="directory for figures and replay"
    )
    p.add_argument("--no-viz", action="store_true", help="do not write figures / replay")
    p.add_argument("--live", action="store_true", help="serve the replay live in meshcat")
    p.add_argument(
        "--engine",
        choices=("lcw", "mujoco"),
        default="lcw",
        help='simulation engine: lcw\'s rigid simulator, or MuJoCo (pip install -e ".[mujoco]")',
    )
    add_engine_arguments(p, "--engine mujoco")
    args = p.parse_args(argv)
    controller_names(p, args)
    args.engine_ref = engine_from_args(p, args, args.engine)
    for what, path in (
        ("--out", None if args.no_viz else args.out),
        ("--json", args.json and args.json.parent),
    ):
        if path is not None and not writable(path):
            p.error(f"{what}: cannot write to the directory {path}")
    args.speed_command = None
    if args.speed is not None or args.speed_schedule is not None:
        from lcw.errors import LcwError
        from lcw.rhc import SpeedSchedule

        try:
            args.speed_command = (
                SpeedSchedule.constant(args.speed)
                if args.speed is not None
                else SpeedSchedule.parse(args.speed_schedule)
            )
        except LcwError as exc:
            p.error(f"{'--speed' if args.speed is not None else '--speed-schedule'}: {exc}")
        if args.controller == "hzd":
            p.error(
                "--speed/--speed-schedule: the HZD controller walks its own orbit; "
                "a speed command is for the RHC"
            )
        gait_options = (args.step_angle, args.step_time, tuple(args.final_velocities))
        if gait_options != (math.pi / 8, 0.8, (1.4, -0.98)):
            p.error(
                "--speed/--speed-schedule walk the gait family's orbits: --step-angle/--step-time/"
                "--final-velocities do not apply"
            )
    elif args.max_speed_change is not None:
        p.error("--max-speed-change needs --speed or --speed-schedule")
    if args.final_velocities[0] + args.final_velocities[1] <= 0:
        p.error(
            f"--final-velocities: the swing foot must come down at impact, DQ1F + DQ2F = "
            f"{args.final_velocities[0] + args.final_velocities[1]:.3g} rad/s must be > 0"
        )
    return p, args


HEADER = (
    f"{'step':>4} {'T (s)':>7} {'q3+ (rad)':>10} {'dq3+ (rad/s)':>12} {'torso err':>10} "
    f"{'|u1| max':>9} {'|u2| max':>9} {'min Fn (N)':>10} {'max Ft/Fn':>9} {'QPs':>4} {'fail':>4} "
    f"{'v (m/s)':>8} {'target':>7}"
)


def format_row(row) -> str:
    r = row.record
    return (
        f"{r.index:4d} {r.duration:7.4f} {r.q_post[2]:10.5f} {r.dq_post[2]:12.5f} {row.torso_error:10.2e} "
        f"{r.max_abs_torque[0]:9.1f} {r.max_abs_torque[1]:9.1f} {r.min_normal_force:10.1f} "
        f"{r.max_friction_ratio:9.3f} {row.qp_solves:4d} {row.qp_failures:4d} {row.speed:8.4f} "
        f"{row.target_speed:7.3f}"
    )


def main(argv: list[str] | None = None) -> int:
    parser, args = parse_args(argv)
    if args.write_settings is not None:
        print(f"settings: {write_controller_settings(parser, args, args.write_settings)}")
        return 0
    from lcw.errors import LcwError
    from lcw.gait import GaitParameters
    from lcw.model import load_walker
    from lcw.walks import WalkOptions, run_walk

    disturbances = disturbances_from_args(parser, args)
    try:
        engine = args.engine_ref.build()
        options = WalkOptions(
            steps=args.steps,
            torso_offset=args.torso_offset,
            torso_rate=args.torso_rate,
            disturbances=disturbances,
        )
        gait_params = GaitParameters(
            step_angle=args.step_angle,
            step_time=args.step_time,
            final_velocities=tuple(args.final_velocities),
        )
    except LcwError as exc:
        parser.error(str(exc))
    print(
        f"lcw walk on {args.engine_ref.label if args.engine_set else args.engine}: {args.controller}, "
        f"torso perturbation ({args.torso_offset:+.4f} rad, "
        f"{args.torso_rate:+.4f} rad/s)",
        flush=True,
    )
    walker = load_walker()
    t0 = time.perf_counter()
    rhc = args.controller != "hzd"
    if not rhc and (args.step_angle, args.step_time, tuple(args.final_velocities)) != (
        math.pi / 8,
        0.8,
        (1.4, -0.98),
    ):
        print(
            "note: the HZD controller walks its own periodic orbit: "
            "--step-angle/--step-time/--final-velocities do not apply to it"
        )
    if args.speed_command is not None:
        from lcw.gait import family_path
        from lcw.rhc import SpeedRamp

        if not family_path(walker).exists():
            print(f"building the gait family (once; cached in {family_path(walker).parent}) ...", flush=True)
        ramp = (
            SpeedRamp()
            if args.max_speed_change is None
            else SpeedRamp(args.max_speed_change, min(0.025, args.max_speed_change))
        )
        extra = {"speed": args.speed_command, "ramp": ramp}
    else:
        extra = {"gait_params": gait_params} if rhc else {}
    spec = controller_spec(parser, args, walker, **extra)
    if disturbances.pushes:
        from lcw.walks import walk_orbit

        check_step_time(parser, disturbances, walk_orbit(spec, walker).period)
    if spec.family is not None:
        print(f"gait family: {len(spec.family.members)} orbits, {spec.family.describe_range()}")
    print(spec.label)
    if spec.gait is not None:
        print(spec.gait.summary())
    print(f"  (designed in {time.perf_counter() - t0:.1f} s)")
    initial = max(abs(args.torso_offset), abs(args.torso_rate))
    print(
        f"initial torso error {initial:.2e} (the larger of |offset| in rad and |rate| in rad/s)", flush=True
    )
    if not disturbances.none:
        print(f"disturbances: {disturbances.describe(walker)}", flush=True)
    print(HEADER, flush=True)
    progress = Progress(args.steps)

    def on_step(row) -> None:
        progress.close()
        print(format_row(row), flush=True)
        progress.update(row.record.index + 1)

    try:
        report = run_walk(spec, walker, options, on_step=on_step, engine=engine)
    except LcwError as exc:
        print(f"walk.py: error: {exc}", file=sys.stderr)
        return 2
    finally:
        progress.close()
    print(report.summary())
    written = []
    if args.json is not None:
        changed = {"engine_settings": args.engine_ref.as_dict()} if args.engine_set else {}
        write_json(args.json, {**report.to_json(), **changed})
        written.append(str(args.json))
    if not args.no_viz:
        from lcw.visualization import render_run

        paths = render_run(report, args.out, live=args.live)
        written += [str(p) for p in paths.values()]
    if written:
        print("files: " + ", ".join(written))
    return 0 if report.result.ok else 1


if __name__ == "__main__":
    sys.exit(main())
