#!/usr/bin/env python
"""Sim-to-sim: the controller on lcw's rigid simulator and on MuJoCo, and a sweep of MuJoCo's contact
settings.

Walks ``--steps`` steps from the orbit (torso perturbed as in scripts/walk.py) on both engines and prints the
gap as a Markdown table (period, speed, peak torque, torso errors, impact duration, contact force, slip);
then, unless ``--no-sweep``, walks on MuJoCo at each contact time constant (``solref``, s) and time step, and
at each friction coefficient of ``--mus`` (the controller keeps its own), and prints how far it walked. Exit
status 2 for bad options. ``--engine-set PATH=VALUE`` (repeatable) changes any field of MuJoCo's settings
(lcw.engines.MujocoSettings) for every walk on it; the sweeps then set their own time constant, time step and
friction.

    python scripts/sim_to_sim.py --steps 30 --json out/sim_to_sim.json
    python scripts/sim_to_sim.py --timeconsts 0.005 0.01 0.02 --timesteps 0.0005 0.001 --mus 0.6
    python scripts/sim_to_sim.py --no-sweep --impact hold     # the last torques held through MuJoCo's impact
    python scripts/sim_to_sim.py --no-sweep --engine-set impact_law.saturation=scale --engine-set mu=0.6
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lcw.cli import (
    add_controller_arguments,
    add_engine_arguments,
    controller_names,
    controller_spec,
    engine_from_args,
    number,
    writable,
    write_json,
)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=number(int, 1, 1000), default=30, help="steps per walk")
    add_engine_arguments(p, "MuJoCo")
    p.add_argument(
        "--timeconsts",
        type=number(float, 0.0, 1.0, low_open=True),
        nargs="+",
        default=[0.002, 0.005, 0.01, 0.02, 0.04],
        metavar="S",
        help="solref time constants to sweep (s)",
    )
    p.add_argument(
        "--timesteps",
        type=number(float, 0.0, 0.01, low_open=True),
        nargs="+",
        default=[0.00025, 0.0005, 0.001],
        metavar="S",
        help="MuJoCo time steps to sweep (s)",
    )
    p.add_argument(
        "--mus",
        type=number(float, 0.0, 10.0, low_open=True),
        nargs="*",
        default=[0.6, 1.0],
        metavar="MU",
        help="MuJoCo friction coefficients to sweep (none: no friction sweep)",
    )
    p.add_argument(
        "--impact",
        choices=("servo", "hold"),
        help="hip torques during MuJoCo's impact: servo the torso to the rigid impact map's post-impact "
        "state (default), or hold the last torques; the same as --engine-set impact_law=servo|hold, "
        "before the --engine-set options",
    )
    p.add_argument("--no-sweep", action="store_true", help="only the gap at MuJoCo's defaults")
    p.add_argument("--json", type=Path, default=None, metavar="PATH", help="write the results here")
    add_controller_arguments(p)
    args = p.parse_args(argv)
    controller_names(p, args)
    if args.json is not None and not writable(args.json.parent):
        p.error(f"--json: cannot write to the directory {args.json.parent}")
    from lcw.errors import LcwError
    from lcw.model import load_walker
    from lcw.studies.sim_to_sim import friction_sweep, friction_table, gap, gap_table, sweep, sweep_table
    from lcw.walks import WalkOptions

    engine = engine_from_args(p, args, "mujoco", [f"impact_law={args.impact}"] if args.impact else [])
    settings = engine.mujoco_settings()
    try:
        options = WalkOptions(steps=args.steps)
    except LcwError as exc:
        p.error(str(exc))
    walker = load_walker()
    spec = controller_spec(p, args, walker)
    try:
        rigid, mujoco = gap(spec, walker, options, settings)
        print(
            f"{spec.label}, {args.steps} steps from the orbit, torso perturbed by "
            f"({options.torso_offset} rad, {options.torso_rate} rad/s); MuJoCo at its default settings"
            f"{''.join(f', {o}' for o in engine.overrides)}: time step {settings.timestep * 1e3:g} ms, "
            f"control at {settings.control_rate:g} Hz, impact law {settings.impact_law}\n"
        )
        print(gap_table(rigid, mujoco, spec.limits.u_max), flush=True)
        print(f"\nMuJoCo: {mujoco.message}\n", flush=True)
        results, frictions = [], []
        if not args.no_sweep:
            results = sweep(
                spec,
                walker,
                options,
                args.timeconsts,
                args.timesteps,
                settings,
                on_run=lambda tc, dt, r: print(
                    f"  solref {tc} s, dt {dt} s: {r.steps} steps, {r.status}", flush=True
                ),
            )
            print("\n" + sweep_table(results), flush=True)
            frictions = friction_sweep(
                spec,
                walker,
                options,
                args.mus,
                settings,
                on_run=lambda mu, r: print(f"  mu {mu}: {r.steps} steps, {r.status}", flush=True),
            )
            if frictions:
                print("\n" + friction_table(frictions))
    except LcwError as exc:
        print(f"sim_to_sim.py: error: {exc}", file=sys.stderr)
        return 2
    if args.json is not None:
        write_json(
            args.json,
            {
                "controller": spec.name,
                "impact_law": type(settings.impact_law).__name__,
                "engine": engine.as_dict(),
                "steps": args.steps,
                "rigid": rigid.to_json(),
                "mujoco": mujoco.to_json(),
                "sweep": [{"timeconst": tc, "timestep": dt, **r.to_json()} for tc, dt, r in results],
                "friction": [{"mu": mu, **r.to_json()} for mu, r in frictions],
            },
        )
        print(f"files: {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
