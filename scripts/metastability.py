#!/usr/bin/env python
"""The mean first passage time (MFPT, the expected steps up to a fall) of controllers under sensor noise,
random pushes and rough ground, by Monte Carlo walks and from the step-to-step chain on a mesh of the
post-impact section.

    python scripts/metastability.py [--controller hzd rhc default] [--settings FILE ...] [--set PATH=VALUE]
        [--noise SIGMA_Q ...] [--rate-factor F] [--push-sigma SIGMA ...] [--push-point hip|torso]
        [--rough-ground SIGMA ...] [--block-width W]
        [--walks N] [--steps N] [--no-walks]
        [--directions D] [--points P] [--width W] [--draws K] [--pilot K] [--outside nearest|fall] [--no-mesh]
        [--json PATH] [--figure PATH] [--workers N | --scheduler tcp://HOST:8786] [--table PATH] [--resume]

Every controller walks from its orbit under each disturbance level: sensor noise of std SIGMA_Q rad on the
angles and F * SIGMA_Q rad/s on the rates (held 5 ms), and a push on every step on --push-point, its impulse
from N(0, SIGMA^2) N s at a uniformly random time of the step (lcw.analysis.disturbances), and rough ground
whose height changes by N(0, SIGMA^2) m at every --block-width m, each walk on its own ground drawn from its
seed (lcw.analysis.rough). Two estimates (lcw.studies.mfpt):

- walks: --walks walks (seeds 0 to N-1) of up to --steps steps from the orbit, the MFPT of their falls
  (maximum likelihood, geometric model) with its 95 % interval; no fall gives a lower bound;
- chain: a pilot of --pilot one-step draws from the orbit, a mesh of --points points on each of its
  --directions principal directions (+- --width root-mean-squares), --draws one-step draws from every mesh
  point, each outcome snapped to its cell or a fall; lambda_2 of the chain, 1 / (1 - lambda_2) and the
  expected steps from the orbit. On rough ground the state is the section's and the last step's height
  change, and every step drawn walks its own rough ground from the stance foot on.

Every step drawn and every walk is a case of a sweep: --workers N runs them on N local processes, --scheduler
on a Dask cluster; one row per case goes to --table (Parquet) and --resume skips the cases already there. It
prints a line per controller and level, writes the JSON (--json) and the figure of the MFPT against the level
(--figure). The defaults take minutes on 2 cores; docs/howto/metastability.md gives the large runs.
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import replace
from pathlib import Path

from lcw.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    controller_names,
    controller_ref,
    number,
    open_sweep,
    positive_int,
    sweep_options,
    writable,
    write_json,
)
from lcw.model.ground import BLOCK_WIDTH, BLOCK_WIDTH_RANGE, MAX_ROUGHNESS, ROUGH_START


def parse(argv: list[str] | None) -> tuple[argparse.ArgumentParser, argparse.Namespace]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    add_controller_arguments(p, default=("hzd", "rhc", "default"), multiple=True)
    g = p.add_argument_group("disturbances (unknown to the controllers)")
    g.add_argument(
        "--noise",
        type=number(float, 0.0, 0.1, low_open=True),
        nargs="*",
        default=[1e-3, 2e-3],
        metavar="SIGMA_Q",
        help="sensor noise levels: std on the angles (rad), in (0, 0.1] (default 1e-3 2e-3; none: no noise)",
    )
    g.add_argument(
        "--rate-factor",
        type=number(float, 0.0, 100.0),
        default=10.0,
        metavar="F",
        help="the noise on the rates is F * SIGMA_Q rad/s (default 10)",
    )
    g.add_argument(
        "--push-sigma",
        type=number(float, 0.0, 100.0, low_open=True),
        nargs="*",
        default=[2.0],
        metavar="SIGMA",
        help="random push levels: std of the impulse on every step (N s), in (0, 100] (default 2)",
    )
    g.add_argument(
        "--push-point",
        choices=("hip", "torso"),
        default="hip",
        help="where the random pushes act (default hip)",
    )
    g.add_argument(
        "--rough-ground",
        type=number(float, 0.0, MAX_ROUGHNESS, low_open=True),
        nargs="*",
        default=[],
        metavar="SIGMA",
        help="rough ground levels: std of the height change at every block edge (m), in "
        f"(0, {MAX_ROUGHNESS:g}], from {ROUGH_START:g} m on, each walk on its own ground drawn from its seed "
        "(default none)",
    )
    g.add_argument(
        "--block-width",
        type=number(float, *BLOCK_WIDTH_RANGE),
        default=None,
        metavar="W",
        help=f"rough ground: the blocks' width (m), in [{BLOCK_WIDTH_RANGE[0]:g}, {BLOCK_WIDTH_RANGE[1]:g}] "
        f"(default {BLOCK_WIDTH:g})",
    )
    w = p.add_argument_group("Monte Carlo walks")
    w.add_argument(
        "--walks", type=number(int, 1, 100000), default=4, help="walks, seeds 0 to N-1 (default 4)"
    )
    w.add_argument(
        "--steps", type=number(int, 1, 100000), default=40, help="steps per walk at most (default 40)"
    )
    w.add_argument("--no-walks", action="store_true", help="skip the walks")
    m = p.add_argument_group("step-to-step chain")
    m.add_argument("--directions", type=number(int, 1, 5), default=2, help="principal directions (default 2)")
    m.add_argument(
        "--points", type=number(int, 1, 101), default=3, help="points per direction, odd (default 3)"
    )
    m.add_argument(
        "--width",
        type=number(float, 0.0, 10.0, low_open=True),
        default=2.0,
        help="the mesh's half width, in rms of the spread along each direction (default 2)",
    )
    m.add_argument(
        "--draws", type=positive_int, default=4, help="steps drawn from every mesh point (default 4)"
    )
    m.add_argument(
        "--pilot", type=number(int, 2, 100000), default=8, help="steps drawn from the orbit (default 8)"
    )
    m.add_argument(
        "--outside",
        choices=("nearest", "fall"),
        default="nearest",
        help="an outcome outside the mesh is snapped to the nearest cell, or is a fall (default nearest)",
    )
    m.add_argument("--mesh-seed", type=number(int, 0), default=0, help="the draws' seeds derive from it")
    m.add_argument("--no-mesh", action="store_true", help="skip the chain")
    p.add_argument(
        "--json", type=Path, default=Path("out/metastability.json"), help="default out/metastability.json"
    )
    p.add_argument(
        "--figure", type=Path, default=Path("out/metastability.png"), help="default out/metastability.png"
    )
    add_sweep_arguments(p, "out/metastability.parquet")
    args = p.parse_args(argv)
    controller_names(p, args)
    if args.points % 2 == 0:
        p.error(f"argument --points: {args.points} must be odd (the orbit is the mesh's centre)")
    if not (args.noise or args.push_sigma or args.rough_ground):
        p.error("argument --noise, --push-sigma, --rough-ground: give at least one disturbance level")
    if args.block_width is not None and not args.rough_ground:
        p.error("argument --block-width: only rough ground has it (add --rough-ground SIGMA ...)")
    if args.no_walks and args.no_mesh:
        p.error("argument --no-walks, --no-mesh: nothing left to do")
    for what, path in (("--json", args.json), ("--figure", args.figure)):
        if not writable(path.parent):
            p.error(f"argument {what}: cannot write to the directory {path.parent}")
    return p, args


def measurements(p: argparse.ArgumentParser, args: argparse.Namespace) -> list:
    """A :class:`lcw.studies.mfpt_report.Measurement` to fill for every controller and level."""
    from lcw.analysis.disturbances import Disturbances, RandomPushes, SensorNoise
    from lcw.analysis.rough import RoughGround
    from lcw.errors import LcwError
    from lcw.studies.mfpt import Scenario
    from lcw.studies.mfpt_report import Measurement

    out = []
    for name in args.controller:
        ref = controller_ref(p, args, name)
        levels = [("noise", s, Disturbances(noise=SensorNoise(s, args.rate_factor * s))) for s in args.noise]
        levels += [
            ("random_push", s, Disturbances(random_pushes=RandomPushes(s, args.push_point)))
            for s in args.push_sigma
        ]
        width = BLOCK_WIDTH if args.block_width is None else args.block_width
        levels += [("rough_ground", s, Disturbances(rough=RoughGround(s, width))) for s in args.rough_ground]
        for kind, level, d in levels:
            try:
                out.append(Measurement(kind, level, Scenario.of(ref, d, name)))
            except LcwError as exc:
                p.error(f"{name}: {exc}")
    return out


def main(argv: list[str] | None = None) -> int:
    p, args = parse(argv)
    options = sweep_options(p, args)
    from lcw.errors import LcwError
    from lcw.studies.machine import cpu_model, machine_info
    from lcw.studies.mfpt import MeshSettings, passages, step_chains
    from lcw.studies.mfpt_report import HEADER, direction_line, series, table_line
    from lcw.sweeps import summary
    from lcw.visualization import plot_mfpt

    todo = measurements(p, args)
    scenarios = [m.scenario for m in todo]
    try:
        settings = MeshSettings(
            args.directions, args.points, args.width, args.draws, args.pilot, args.outside, args.mesh_seed
        )
    except LcwError as exc:
        p.error(str(exc))
    print(f"{len(todo)} scenarios on {cpu_model()}; table {args.table}")
    t0 = time.perf_counter()
    try:
        with open_sweep(p, options) as sweep:
            walks = (
                [None] * len(todo)
                if args.no_walks
                else passages(sweep, scenarios, range(args.walks), args.steps)
            )
            chains = [None] * len(todo) if args.no_mesh else step_chains(sweep, scenarios, settings)
    except LcwError as exc:
        p.error(str(exc))
    wall = time.perf_counter() - t0
    done = [replace(m, walks=w, chain=c) for m, w, c in zip(todo, walks, chains, strict=True)]
    print(HEADER)
    for m in done:
        print(table_line(m))
    for m in done:
        if (line := direction_line(m)) is not None:
            print(line)
    rows = [r for m in done for part in (m.walks, m.chain) if part is not None for r in part.rows]
    print(
        f"{summary(rows)}; {wall:.0f} s wall on {options.workers if not options.scheduler else 'the'} workers"
    )
    plot_mfpt(series(done), args.figure, "MFPT against the disturbance's level")
    settings_record = {k: getattr(args, k) for k in SETTINGS}
    report = {"machine": machine_info(), "wall_time_s": wall, "settings": settings_record}
    write_json(args.json, {**report, "scenarios": [m.as_dict() for m in done]})
    print(f"files: {args.json}, {args.figure}")
    return 0


SETTINGS = ("controller", "noise", "rate_factor", "push_sigma", "push_point", "rough_ground", "block_width")
SETTINGS += ("walks", "steps", "directions")
SETTINGS += ("points", "width", "draws", "pilot", "outside", "mesh_seed", "overrides", "decisions")
"""The options the JSON report records."""


if __name__ == "__main__":
    sys.exit(main())
