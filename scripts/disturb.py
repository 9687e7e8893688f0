#!/usr/bin/env python
"""Disturbance rejection, controllers side by side: pushes, model error, slopes, sensor noise.

    python scripts/disturb.py --suite [--controller NAME ...] [--rows push slope mass noise mixture ...]
                              [--engine lcw|mujoco [--control-rate HZ] [--engine-set PATH=VALUE ...]]
                              [--steps N] [--noise-seeds N] [--push-times S ...] [--push-scan minimum]
                              [--resolution N_S] [--max-push N_S] [--unlimited]
                              [--json PATH] [--out DIR]
                              [--workers N | --scheduler tcp://HOST:8786] [--table PATH] [--resume]
    python scripts/disturb.py [--controller hzd rhc default] [--settings FILE ...] (default hzd rhc)
                              [--set PATH=VALUE] [--scenario push|model|slope|noise|all]
                              [--json PATH] [--out DIR] [--steps N] [--torque-limit N_M]

``--suite`` (lcw.studies.comparison, its numbers lcw.studies.suite_settings): the comparison of the goals,
one table in one run, a column per controller (default: hzd, rhc, rhc-p and the registry's default
controller), a row per disturbance:
- push, a row per point (hip, torso) and direction: the envelope over the phases --push-times (default 0.05,
  0.15, ..., 0.75 s of step 1, scaled by T / 0.8 s for a nominal step T shorter than 0.8 s). A phase's figure
  is the largest impulse I of the grid (--resolution, up to --max-push, default 0.5 and 40 N s) such that
  every grid impulse up to I is recovered at that phase (back within --tol of the orbit, every step physical,
  peak |u| <= --torque-limit); the cell shows the least over the phases and its phase (with --unlimited also
  at any torque, in parentheses). A push row passes when at no phase it is below the HZD's (also at any
  torque with --unlimited). --push-scan minimum stops every phase at the smallest first failure (cheaper;
  the other phases' figures are then lower bounds);
- slopes -4..+4 deg and plant torso masses 7..13 kg, every 0.5 (the controller keeps its 10 kg model): walks
  --steps steps within the torque limit and settles onto a periodic orbit within 15 % of the nominal speed;
- noise 1e-3 rad / 1e-2 rad/s, 3e-3 / 3e-2 and 5e-3 / 5e-2, held 5 ms, --noise-seeds seeds (default 5):
  walks --steps steps within the torque limit;
- three mixtures (slope +-1 deg, torso mass +-8 %, noise 1e-3 / 1e-2, a 3 N s push at 0.4 s of step 1): as
  noise;
- speed-push: 0.8 -> 1.2 and 1.2 -> 0.8 m/s commanded at step 2, a 5 N s push (torso backward, hip forward)
  at 0.3 s of step 2 or 3: walks, settles, its last step within 2 % of the command (the HZD: n/a);
- double-push: two pushes at 0.4 s of steps 1 and 2 (12 N s torso backward, 15 N s hip forward); push-train:
  8 N s at 0.4 s of each of steps 1-10, each point and direction: as noise.
It prints the table (Markdown) with a summary line per controller (cases passed of the total), the push
envelopes phase by phase, each controller's failures, and the README's compact table, and draws
out/disturb_suite.png (the envelopes over the phase, the HZD's dashed, and a pass/fail matrix).
``--engine mujoco`` runs every walk of the suite on MuJoCo (``--control-rate`` ticks per second, default
1000; ``--engine-set PATH=VALUE``, repeatable, changes a field of its lcw.engines.MujocoSettings, e.g.
``--engine-set impact_law.saturation=scale``): the same rows and cases, each disturbance applied by MuJoCo (a
push as a force over 5 ms), every walk started from the controller's orbit and judged by the same rules; the
tables, the figure, the sweep table's columns and the JSON name the engine and its settings. Without
``--suite`` the walks run on lcw's engine only.
Without ``--suite``:

For each controller: its periodic orbit z*, then from z* (lcw.studies.disturbance_suite)
- push: the largest horizontal impulse (N s) on the torso or the hip, forward and backward, at mid-step,
  that the walker recovers from (bisection), with and without the torque limit;
- model: the controller's model with the torso mass off by -20% and +20%;
- slope: ground inclined by +2 (downhill) and -2 (uphill) degrees, unknown to the controller;
- noise: Gaussian noise on the measured state, sampled and held every 5 ms.
Prints a table per scenario (Markdown, README-ready), writes JSON and figures (out/disturb_*.png).
``--set`` applies to every controller given (e.g. ``--set disturbance.rate=inf`` with
``--settings rhc-o rhc2-o``). With or without ``--suite``, every run (a whole push search is one) is a case
of a sweep: ``--workers N`` runs them on N local worker processes, ``--scheduler tcp://HOST:8786`` on a Dask
cluster; one row per case goes to ``--table`` (Parquet, default in --out), and ``--resume`` skips the cases
already there.
"""

from __future__ import annotations

import argparse
import sys

from lcw.cli import (
    add_controller_arguments,
    add_sweep_arguments,
    arguments_record,
    controller_names,
    controller_ref,
    open_sweep,
    sweep_options,
    write_json,
)
from lcw.cli.suite_args import add_suite_arguments, comparison_settings, suite_engine, suite_settings


def main(argv: list[str] | None = None) -> int:
    from lcw.studies.disturbance_suite import SCENARIOS

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap, default=("hzd", "rhc"), multiple=True)
    add_suite_arguments(ap)
    add_sweep_arguments(ap, None, "disturb.parquet in --out")
    args = ap.parse_args(argv)
    controller_names(ap, args)
    options = sweep_options(ap, args, args.out / "disturb.parquet")
    if args.suite:
        return comparison(ap, args, options)
    if args.engine not in (None, "lcw") or args.control_rate is not None or args.engine_set:
        ap.error("--engine/--control-rate/--engine-set: only the comparison suite (--suite) runs on MuJoCo")
    args.steps = args.steps or 15
    args.noise_seeds = args.noise_seeds or 1

    import time

    from lcw.controllers import shared_walker
    from lcw.studies.disturbance_suite import (
        example_push,
        markdown_tables,
        orbit_line,
        suite_cases,
        suite_results,
    )
    from lcw.studies.machine import machine_info
    from lcw.sweeps import summary
    from lcw.visualization import push_bars, push_example

    walker = shared_walker()
    names = tuple(dict.fromkeys(args.controller))
    scenarios = SCENARIOS if args.scenario == "all" else (args.scenario,)
    refs = [controller_ref(ap, args, name) for name in names]
    specs = [ref.spec() for ref in refs]
    suite = suite_settings(args)
    args.out.mkdir(parents=True, exist_ok=True)
    orbits, cases, results = {}, {}, {}
    for ref, spec in zip(refs, specs, strict=True):
        t0 = time.perf_counter()
        orbits[spec.name] = orbit = spec.orbit(walker)
        print(orbit_line(spec, orbit, time.perf_counter() - t0), flush=True)
        if "push" in scenarios and args.push_time is not None and args.push_time >= orbit.period:
            ap.error(
                f"--push-time {args.push_time:g} s is not within a step of {spec.label} "
                f"(period {orbit.period:.4f} s)"
            )
        cases[spec.name] = suite_cases(ref, orbit, scenarios, suite)
    with open_sweep(ap, options) as sweep:
        rows = sweep.run([c for name in cases for c in cases[name]])
    print(f"{summary(rows)}; table {args.table}" + (f" ({sweep.resumed} resumed)" if sweep.resumed else ""))
    start = 0
    for spec in specs:
        mine = rows[start : start + len(cases[spec.name])]
        start += len(mine)
        print(f"{spec.label}:")
        results[spec.name] = {
            "orbit": orbits[spec.name].as_dict(),
            **suite_results(cases[spec.name], mine, lambda m: print(m, flush=True)),
        }
    print()
    print(markdown_tables(results, specs, scenarios, suite))
    figures = []
    if "push" in scenarios:
        keys = [f"{p}_{d}" for p in args.points for d in args.directions]
        variants = [("", None, "")] + (
            [] if args.no_limited else [("_within_torque_limit", "//", f", |u| <= {args.torque_limit:g} N m")]
        )
        largest = {
            sp.label: {k: v["largest_recovered_Ns"] for k, v in results[sp.name]["push"].items()}
            for sp in specs
        }
        figures.append(str(push_bars(largest, keys, variants, args.out / "disturb_pushes.png")))
        runs = [
            (sp.label, example_push(walker, sp, orbits[sp.name], args.example_push, suite)) for sp in specs
        ]
        when = "mid-step" if args.push_time is None else f"t = {args.push_time:g} s"
        title = f"forward push of {args.example_push:g} N s on the hip at {when} of step {args.push_step}"
        figures.append(
            str(push_example(runs, args.torque_limit, title, args.out / "disturb_push_example.png"))
        )
        print("figures: " + ", ".join(figures))
    if args.json:
        write_json(
            args.json,
            {
                "results": results,
                "figures": figures,
                "settings": arguments_record(args),
                "machine": machine_info(),
            },
        )
        print(f"wrote {args.json}")
    return 0


def comparison(ap: argparse.ArgumentParser, args: argparse.Namespace, options: object) -> int:
    """``--suite``: the cases on the sweep of ``options`` (or those of ``--reduce``), then the table, the
    figure and the JSON."""
    import json
    import time

    from lcw.errors import LcwError
    from lcw.model import load_walker
    from lcw.studies.comparison import (
        column_label,
        nominal_text,
        nominal_walk,
        suite_cases,
        suite_context,
        suite_controllers,
        suite_rows,
    )
    from lcw.studies.comparison_cases import case_result, sweep_cases
    from lcw.studies.comparison_table import cell_text, reduce_cases
    from lcw.studies.machine import machine_info
    from lcw.sweeps import summary
    from lcw.visualization import comparison_figure

    t0 = time.perf_counter()
    source, results = args, None
    if args.reduce is not None and (args.engine or args.control_rate is not None or args.engine_set):
        ap.error("--engine/--control-rate/--engine-set: --reduce takes the engine its suite's JSON ran on")
    if args.reduce is not None:
        try:
            data = json.loads(args.reduce.read_text())
            source, results = argparse.Namespace(**data["settings"]), data["cases"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            ap.error(f"--reduce: {args.reduce} is not the JSON of a suite: {exc}")
    given = (
        source.controller if args.reduce is not None else (args.controller if args.controller_given else None)
    )
    names = tuple(dict.fromkeys(given or suite_controllers()))
    refs = [controller_ref(ap, args, name, check=False) for name in names]
    try:
        engine = suite_engine(source, check=args.reduce is None)
        settings = comparison_settings(source)
        if results is None:
            for ref in refs:
                suite_context(ref)
    except LcwError as exc:
        ap.error(str(exc))
    labels = {name: column_label(name) for name in names}
    rows = suite_rows(settings, load_walker().params.MT)
    cases = suite_cases(refs, rows, engine)
    size = f"{len(rows)} rows x {len(names)} controllers = {len(cases)} cases"
    print(f"disturbance suite on {engine.label}: {size}", flush=True)
    if results is None:
        nominal = {ref.name: nominal_walk(ref, settings, engine) for ref in refs}
    else:
        nominal = data.get("nominal") or {}
    for name, walk in nominal.items():
        print(nominal_text(labels.get(name, name), walk, settings, engine.label), flush=True)
    if results is None:
        with open_sweep(ap, options) as sweep:
            swept = sweep.run(sweep_cases(cases, settings))
        results = [case_result(r) for r in swept]
        for case, r in zip(cases, results, strict=True):
            print(
                f"  {labels[case.controller.name]} | {case.row.label}: {cell_text(case.row, r)} "
                f"({r['wall_time_s']:.1f} s)",
                flush=True,
            )
        print(
            f"{summary(swept)}; table {args.table}" + (f" ({sweep.resumed} resumed)" if sweep.resumed else "")
        )
    table = reduce_cases(results, rows, names, labels, engine=engine.label)
    print("\n" + table.markdown() + "\n")
    if any(r.kind == "push" for r in rows):
        print("Push envelopes (N s; >= a lower bound; at any torque in parentheses):\n")
        print(table.envelope_markdown() + "\n")
    for name in names:
        for line in table.failures(name):
            print(f"{labels[name]} fails: {line}")
    print("\nCompact (README):\n\n" + table.compact_markdown() + "\n")
    args.out.mkdir(parents=True, exist_ok=True)
    figure = comparison_figure(
        *table.figure_data(),
        args.out / "disturb_suite.png",
        title=f"engine: {engine.label}",
        reference=labels.get(table.reference or ""),
    )
    wall = time.perf_counter() - t0
    print(f"figure: {figure}\nwall time {wall:.0f} s")
    if args.json:
        write_json(
            args.json,
            {
                "engine": engine.as_dict(),
                "nominal": nominal,
                "cases": results,
                "table": table.as_dict(),
                "settings": arguments_record(source),
                "figure": str(figure),
                "wall_time_s": wall,
                "machine": machine_info(),
            },
        )
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
