"""Benchmarks on one core: realtime factor, decision time, nonlinear vs QP, model call cost, profile, goals.

    python scripts/bench.py [--json PATH] [--steps N] [--decisions N_c] [--nonlinear-states N] [--no-pin]
                            [--controller NAME] [--set PATH=VALUE]

- realtime_factor: simulated time / wall time of an N-step (default 30) closed-loop walk, RHC (from its
  orbit with the torso off by (0.005 rad, 0.03 rad/s), so that the decisions have work to do) and HZD (on the
  compiled path, and on the SciPy path for comparison); decisions_per_simulated_second of the RHC walk;
- decision_time_median_s / _p95_s: wall time of one RHC decision (prediction + linearization + QP);
  decision_time_over_paper_rhc (for any other RHC): the median over that of the paper's RHC (``rhc``) on the
  same walk, the two walks alternating in the same process (``--ratio-rounds``, 5), the median of the rounds'
  ratios;
- nonlinear_vs_qp_time_ratio: eq. (20) of the walk's decisions solved again by SLSQP on the nonlinear
  prediction (lcw.rhc.nonlinear: the decision problem's merit, bounds and constraint rows), with the
  prediction's sensitivities and with SciPy's finite differences, both from P = 0, and with the sensitivities
  from the P the RHC's decision started from, each stopped as soon as it is as accurate as the RHC's decision,
  over the RHC decision time; with the accuracy of both (lcw.studies.bench_nonlinear);
- model calls: Pinocchio (lcw.model.Walker) against the closed-form model (lcw.model.closed_form), us per
  call;
- prediction: one torso prediction psi+ with sensitivities (eqs. 18-19) over a whole step, on the compiled
  backend (compiled_prediction_s) against the Pinocchio reference implementation, us per call;
- engines: the same walk on lcw's rigid simulator and on MuJoCo at a 1 kHz control rate (lcw.engines), the
  realtime factor of each side by side (mujoco_realtime_factor; mujoco_loop_realtime_factor: with the
  controller's decisions' wall time taken out), and bare mj_step calls at the same time step
  (mujoco_bare_realtime_factor);
- goals: four ratios of these, each with its goal and aim (lcw.studies.bench_goals): the RHC's realtime
  factor over the limit its decisions allow, the median decision over one compiled prediction, MuJoCo with
  the controller over bare mj_step, and the same with the controller's decisions taken out;
- profile: cProfile of a 3-step RHC walk, the own time by component. Boost.Python functions (Pinocchio,
  ProxSuite) are invisible to cProfile: their time is in the own time of the lcw function calling them
  (the model-call table gives their cost per call).
- sweeps (``--sweeps``, instead of the above, on all cores): a 20-case basin sweep (lcw.sweeps.campaign)
  in this process, on a Dask LocalCluster of 1 and of 2 worker processes, each started cold (the workers
  import lcw and build their walker and controller) and again warm; the speed-up of 2 workers over 1, the
  overhead of Dask over the in-process loop, the workers' time outside the cases (scheduling, transfers,
  idle: 1 - the cases' summed wall times / (workers x the sweep's wall time)), and the cost of a case with
  and without the per-process cache; the same on 2 local worker processes (lcw.sweeps.local); and the whole
  basin command (scripts/basin.py, a 5 x 5 grid, ``--command-steps`` 30 steps each) with --workers 2 and
  --workers 1 in turn, ``--command-rounds`` times: its speed-up, start-up, imports and kernel loading
  included, with its goal (>= 1.8).
- with ``--family``: the gait family (lcw.gait.gait_family) built cold into an empty cache directory and then
  loaded from it, wall time of each (``--family-only``: only that).
The process pins itself to core 0 (like ``taskset -c 0``) unless --no-pin or --sweeps. No result is asserted,
and no goal fails the run. The CPU is printed and written with every timing (``cpu`` in the JSON): absolute
times are only comparable on the same machine; compare ratios measured side by side in one run. With
``--controller hzd`` only the HZD walks are timed (the RHC's decision and solver measurements do not apply).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from lcw.cli import (
    add_controller_arguments,
    controller_ref,
    controller_spec,
    number,
    positive_int,
    writable,
    write_json,
)
from lcw.controllers import controller
from lcw.model import load_walker
from lcw.studies.bench_costs import compiled_prediction_s, cost_lines, model_call_costs, prediction_costs
from lcw.studies.bench_goals import goal_ratios, ratio_lines, summary_lines
from lcw.studies.bench_nonlinear import nonlinear_lines, nonlinear_vs_qp
from lcw.studies.bench_profile import profile_lines, profile_rhc
from lcw.studies.bench_sweeps import command_lines, command_timings, sweep_lines, sweep_timings
from lcw.studies.bench_walks import (
    decision_ratio,
    engine_lines,
    engine_walks,
    family_line,
    family_timings,
    hzd_walk,
    rhc_walk,
)
from lcw.studies.machine import git_revision, machine_info, pin_to_one_core


def say(*lines: str) -> None:
    print("\n".join(lines), flush=True)


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap)
    ap.add_argument("--json", type=Path, metavar="PATH", help="write the report here")
    ap.add_argument("--steps", type=positive_int, default=30)
    ap.add_argument(
        "--nonlinear-states", type=positive_int, default=20, help="decision states re-solved by SLSQP"
    )
    ap.add_argument("--profile-steps", type=positive_int, default=3)
    ap.add_argument(
        "--ratio-rounds",
        type=positive_int,
        default=5,
        help="rounds of the controller's and rhc's walks, alternating, for the ratio of decision times",
    )
    ap.add_argument(
        "--torso-offset",
        type=number(float, -0.5, 0.5),
        default=0.005,
        help="RHC walk: start torso angle offset (rad)",
    )
    ap.add_argument(
        "--torso-rate",
        type=number(float, -5.0, 5.0),
        default=0.03,
        help="RHC walk: start torso rate offset (rad/s)",
    )
    ap.add_argument("--no-pin", action="store_true", help="do not pin the process to core 0")
    ap.add_argument("--sweeps", action="store_true", help="only the sweep benchmark (all cores)")
    ap.add_argument("--sweep-steps", type=positive_int, default=15, help="sweeps: steps per basin case")
    ap.add_argument(
        "--sweep-repeat", type=positive_int, default=2, help="sweeps: warm runs, the fastest counts"
    )
    ap.add_argument(
        "--command-rounds", type=positive_int, default=3, help="sweeps: rounds of the whole basin command"
    )
    ap.add_argument(
        "--command-steps", type=positive_int, default=30, help="sweeps: steps per case of the basin command"
    )
    ap.add_argument(
        "--family", action="store_true", help="also time the gait family, cold and cached (minutes)"
    )
    ap.add_argument("--family-only", action="store_true", help="only time the gait family, cold and cached")
    return ap


def main(argv: list[str] | None = None) -> int:
    ap = parser()
    args = ap.parse_args(argv)
    if args.json is not None and (args.json.is_dir() or not writable(args.json.parent)):
        ap.error(f"--json: cannot write the file {args.json}")
    if args.sweeps:
        report = sweep_timings(controller_ref(ap, args), args.sweep_steps, args.sweep_repeat, say)
        say("", *sweep_lines(report))
        grid = ["--offsets", "-0.005", "-0.0025", "0", "0.0025", "0.005"]
        grid += ["--rates", "-0.03", "-0.015", "0", "0.015", "0.03", "--steps", str(args.command_steps)]
        command = [str(Path(__file__).with_name("basin.py")), *controller_options(args), *grid]
        say(f"\nthe whole basin command (25 cases), --workers 1 and 2 in turn, {args.command_rounds} rounds")
        report["command"] = timed = command_timings(command, args.command_rounds, say)
        report["command_speedup_2_over_1"] = timed["speedup_2_over_1"]
        say("", *command_lines(timed))
        return finish(args, report, report["machine"])
    walker = load_walker()
    spec = controller_spec(ap, args, walker)
    hzd = spec if spec.name == "hzd" else controller("hzd", walker)  # the baseline is always timed
    pinned = False if args.no_pin else pin_to_one_core(0)
    machine = machine_info()
    say(
        f"machine: {machine['cpu']}, {machine['logical_cpus']} logical CPUs, "
        f"{'pinned to core 0' if pinned else 'not pinned'}; Python {machine['python']}, "
        f"Pinocchio {machine['pinocchio']}, ProxSuite {machine['proxsuite']}, SciPy {machine['scipy']}; "
        f"lcw {git_revision()}"
    )
    report: dict = {
        "machine": machine,
        "cpu": machine["cpu"],
        "pinned_core0": pinned,
        "revision": git_revision(),
    }
    if args.family or args.family_only:
        say("gait family, cold (empty cache) and cached ...")
        report["gait_family"] = fam = family_timings(walker)
        say(family_line(fam, machine["cpu"]))
        if args.family_only:
            return finish(args, report, machine)

    say("model calls (us per call, best of 3 x 2000):")
    report["model_calls"] = calls = model_call_costs(walker)
    report["prediction_calls"] = preds = prediction_costs(walker)
    say(*cost_lines(calls, preds))
    summary: dict = {"compiled_prediction_s": compiled_prediction_s(preds)}

    say(f"\nHZD walk, {args.steps} steps ...")
    report["hzd_walk"] = hzd_walk(walker, hzd, args.steps)
    report["hzd_walk_scipy"] = hzd_walk(walker, hzd, args.steps, "scipy")
    say(f"  {report['hzd_walk']}", f"  {report['hzd_walk_scipy']}")
    summary["hzd_realtime_factor"] = report["hzd_walk"]["realtime_factor"]
    summary["hzd_realtime_factor_scipy"] = report["hzd_walk_scipy"]["realtime_factor"]
    if spec.name != "hzd":
        summary.update(rhc_benchmarks(walker, spec, args, report))
    if spec.name not in ("hzd", "rhc"):
        say(
            f"\n{spec.name} and the paper's RHC (rhc), the same walk alternating, "
            f"{args.ratio_rounds} rounds, for the ratio of decision times ..."
        )
        ratio = decision_ratio(
            walker, spec, args.ratio_rounds, args.steps, args.torso_offset, args.torso_rate
        )
        report["decision_ratio"], report["paper_rhc_walk"] = ratio, ratio["paper_walks"][0]
        for k, (mine, paper) in enumerate(zip(ratio["median_s"], ratio["paper_median_s"], strict=True)):
            say(f"  round {k + 1}: {1e3 * mine:.2f} ms / {1e3 * paper:.2f} ms = {mine / paper:.2f}")
        summary["decision_time_over_paper_rhc"] = ratio["ratio"]

    say(f"\nthe same walk on lcw's rigid simulator and on MuJoCo (1 kHz control), {args.steps} steps ...")
    engines = engine_walks(walker, spec, args.steps, args.torso_offset, args.torso_rate)
    if engines is None:
        say('  (mujoco not installed: pip install -e ".[mujoco]")')
    else:
        report["engines"] = engines
        say(*engine_lines(engines))
        summary["mujoco_realtime_factor"] = engines["mujoco"]["realtime_factor"]
        summary["mujoco_loop_realtime_factor"] = engines["mujoco"]["loop_realtime_factor"]
        summary["mujoco_bare_realtime_factor"] = engines["bare_realtime_factor"]
        summary["mujoco_vs_rigid_realtime_ratio"] = (
            engines["mujoco"]["realtime_factor"] / engines["lcw"]["realtime_factor"]
        )
    report.update(summary)
    report["goal_ratios"] = ratios = goal_ratios(summary)
    say("", *summary_lines(summary, spec.name, args.steps), "", *ratio_lines(ratios))
    return finish(args, report, machine)


def controller_options(args: argparse.Namespace) -> list[str]:
    """The controller options of this run, for another script's command line."""
    out = ["--settings", args.settings] if args.settings else ["--controller", args.controller]
    out += ["--decisions", str(args.decisions)] if args.decisions is not None else []
    return out + [x for change in args.overrides for x in ("--set", change)]


def rhc_benchmarks(walker: object, spec: object, args: argparse.Namespace, report: dict) -> dict:
    """The RHC's walk, its decisions against SLSQP, and its profile; returns the summary numbers."""
    report["controller"] = {"name": spec.name, "label": spec.label}
    say(
        f"\n{spec.label} walk, {args.steps} steps, from the orbit with the torso off by "
        f"({args.torso_offset} rad, {args.torso_rate} rad/s) ..."
    )
    walk, _res, ctrl, captured = rhc_walk(walker, spec, args.steps, args.torso_offset, args.torso_rate)
    report["rhc_walk"] = walk
    say(f"  {walk}")

    say(f"\nnonlinear (SLSQP) vs QP on {args.nonlinear_states} decision states ...")
    report["nonlinear_vs_qp"] = nl = nonlinear_vs_qp(ctrl.decisions, captured, args.nonlinear_states)
    report["nonlinear_vs_qp_time_ratio"] = nl["slsqp_grad"]["ratio_of_medians"]
    say(*nonlinear_lines(nl))

    say(f"\nprofile of a {args.profile_steps}-step RHC walk ...")
    report["profile"] = prof = profile_rhc(
        walker, spec, args.profile_steps, args.torso_offset, args.torso_rate
    )
    say(*profile_lines(prof))
    keys = (
        "realtime_factor",
        "decisions_per_simulated_second",
        "decision_time_median_s",
        "decision_time_p95_s",
    )
    return {**{k: walk[k] for k in keys}, "nonlinear_vs_qp_time_ratio": report["nonlinear_vs_qp_time_ratio"]}


def finish(args: argparse.Namespace, report: dict, machine: dict) -> int:
    """The CPU line and the JSON."""
    say(f"(CPU: {machine['cpu']}, {machine['logical_cpus']} logical CPUs)")
    report.setdefault("cpu", machine["cpu"])
    if args.json:
        write_json(args.json, report)
        say(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
