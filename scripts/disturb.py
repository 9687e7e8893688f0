"""Disturbance rejection, HZD and RHC side by side: pushes, model error, slopes, sensor noise.

    python scripts/disturb.py [--controller hzd|rhc|rhc2|rhc-p|...|both ...] [--scenario push|model|...|all]
                              [--json PATH] [--out DIR] [--steps N] [--torque-limit N_M]
                              [--points torso hip] [--directions forward backward] [--no-limited]
                              [--push-step K] [--push-time T]

For each controller: its periodic orbit z* (lcw.poincare), then from z*
- push: the largest horizontal impulse (N s) on the torso or the hip, forward and backward, at mid-step,
  that the walker recovers from (bisection), with and without the torque limit;
- model: the controller's model with the torso mass off by -20% and +20%;
- slope: ground inclined by +2 (downhill) and -2 (uphill) degrees, unknown to the controller;
- noise: Gaussian noise on the measured state, sampled and held every 5 ms.
Prints a table per scenario (Markdown, README-ready), writes JSON and figures (out/disturb_*.png).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import CONTROLLERS, controller_spec, machine_info  # noqa: E402

from lcw import disturbance as dist  # noqa: E402
from lcw import profiles  # noqa: E402
from lcw.cli import number, positive_float, positive_int  # noqa: E402
from lcw.errors import LcwError  # noqa: E402
from lcw.model import load_walker  # noqa: E402
from lcw.poincare import StepMap, find_fixed_point  # noqa: E402

SCENARIOS = ("push", "model", "slope", "noise")

OPTIONS_FROM_ARGS = {
    profiles.robust: lambda a: {
        "check_interval": a.check_interval, "parts": tuple(a.robust_parts), "frequency": a.tracking_frequency,
    },
    profiles.observer: lambda a: {"gain": a.observer_gain, "bound": a.disturbance_bound, "rate": a.disturbance_rate},
    profiles.slope: lambda a: {
        "rate": a.slope_rate, "bound": a.disturbance_bound, "median": a.slope_median, "forces": a.slope_forces,
    },
    profiles.adaptive: lambda a: {"rate": a.torso_mass_rate, "memory": a.torso_mass_memory},
    profiles.noise: lambda a: {
        "gain": a.estimate_gain, "midstep_weight": a.midstep_torque_weight, "first_weight": a.first_torque_weight,
        "frequency": a.tracking_frequency or 15.0,
    },
    profiles.push: lambda a: {"end_weight": a.step_end_weight, "next_step_weight": a.next_step_weight},
}  # fmt: skip
"""The command-line options of each kind of RHC profile (:mod:`lcw.profiles`), as its function's arguments."""


def make_spec(name: str, walker, args):
    """A controller by name: the base controllers (scripts/_common.py) and the profiles of lcw.profiles, with
    the profile's options from the command line."""
    kind = profiles.PROFILES.get(name)
    options = {} if kind is None else OPTIONS_FROM_ARGS[kind.options](args)
    return controller_spec(name, walker, decisions=args.decisions, **options)


def sim_options(args):
    """SimulationOptions with ``--integrator`` (None: the simulator's defaults)."""
    if args.integrator is None:
        return None
    from lcw.hybrid import SimulationOptions

    return SimulationOptions(integrator=args.integrator)


def fmt_outcome(o: dist.Outcome) -> str:
    if o.recovered:
        return f"recovers in {o.steps_to_recover} steps, peak {o.peak_torque:.0f} N m"
    return f"**{o.status}** (step {o.steps_taken}), peak {o.peak_torque:.0f} N m"


def push_search(walker, spec, orbit, args, log) -> dict:
    rows = {}
    t_push = 0.5 * orbit.period if args.push_time is None else args.push_time
    dirs = [(d, w) for d, w in ((1.0, "forward"), (-1.0, "backward")) if w in args.directions]
    for point in args.points:
        for direction, word in dirs:
            for limit in (None,) if args.no_limited else (None, args.torque_limit):
                t0 = time.perf_counter()
                mag, best, fail = dist.largest_push(
                    walker,
                    spec.builder,
                    orbit.z,
                    point,
                    direction,
                    step=args.push_step,
                    time=t_push,
                    steps=args.steps,
                    tol=args.tol,
                    torque_limit=limit,
                    resolution=args.resolution,
                    start=args.push_start,
                    max_impulse=args.max_push,
                    options=sim_options(args),
                )
                key = f"{point}_{word}" + ("" if limit is None else "_within_torque_limit")
                rows[key] = {
                    "largest_recovered_Ns": mag,
                    "at_largest": best.as_dict() if best else None,
                    "smallest_failure": fail.as_dict() if fail else None,
                    "wall_time_s": time.perf_counter() - t0,
                }
                lim = "any torque" if limit is None else f"|u| <= {limit:g} N m"
                why = (
                    f"fails above: {fail.status}, peak {fail.peak_torque:.0f} N m"
                    if fail
                    else "no failure found"
                )
                log(f"  push on the {point}, {word}, {lim}: largest recovered {mag:.2f} N s ({why})")
    return rows


def example_pushes(walker, specs, orbits, args, out: Path) -> str:
    """Torso angle and torques after the same push, for each controller."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True, constrained_layout=True)
    for spec in specs:
        orbit = orbits[spec.name]
        t_push = 0.5 * orbit.period if args.push_time is None else args.push_time
        push = dist.Push("hip", args.example_push, step=args.push_step, time=t_push)
        o = dist.run_push(
            walker,
            spec.builder,
            orbit.z,
            push,
            steps=args.steps,
            tol=args.tol,
            settled_fraction=0.0,
            options=sim_options(args),
        )
        if o.result is None:
            continue
        tr = o.result.trajectory
        axes[0].plot(tr.t, tr.q[:, 2], label=f"{spec.label}: {'recovers' if o.recovered else o.status}")
        axes[1].plot(tr.t, np.abs(tr.u).max(axis=1), label=spec.label)
    axes[0].set_ylabel("torso angle q3 (rad)")
    axes[1].axhline(args.torque_limit, color="gray", ls="--", lw=0.8)
    axes[1].set_ylabel("max(|u1|, |u2|) (N m)")
    axes[1].set_xlabel("time (s)")
    axes[0].legend(fontsize=8)
    when = "mid-step" if args.push_time is None else f"t = {args.push_time:g} s"
    axes[0].set_title(
        f"forward push of {args.example_push:g} N s on the hip at {when} of step {args.push_step}"
    )
    path = out / "disturb_push_example.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def push_bars(results: dict, specs, args, out: Path) -> str:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = [f"{p}_{d}" for p in dist.PUSH_POINTS for d in ("forward", "backward")]
    fig, ax = plt.subplots(figsize=(9, 4), constrained_layout=True)
    variants = (("", None),) if args.no_limited else (("", None), ("_within_torque_limit", "//"))
    width = 0.8 / (len(variants) * len(specs))
    x = np.arange(len(keys))
    i = 0
    for spec in specs:
        rows = results[spec.name].get("push", {})
        for suffix, hatch in variants:
            vals = [rows.get(k + suffix, {}).get("largest_recovered_Ns", np.nan) for k in keys]
            lab = spec.label + ("" if not suffix else f", |u| <= {args.torque_limit:g} N m")
            ax.bar(
                x + (i - 0.5 * len(variants) * len(specs) + 0.5) * width, vals, width, label=lab, hatch=hatch
            )
            i += 1
    ax.set_xticks(x, [k.replace("_", " ") for k in keys])
    ax.set_ylabel("largest recovered impulse (N s)")
    ax.legend(fontsize=8)
    path = out / "disturb_pushes.png"
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--controller",
        nargs="+",
        choices=(*CONTROLLERS, *profiles.PROFILES, "both"),
        default=["both"],
        help="one or more controllers; both = hzd and rhc (default); rhc-r, rhc2-r: robust variants; "
        "rhc-o, rhc2-o: with the disturbance observer; rhc-a, rhc2-a (rhc-at, rhc2-at): adaptive torso "
        "mass (and tracking); rhc-n: the noise profile (notes/noise.md); rhc-p (rhc-pl): free step end "
        "against pushes (and tracking limits; notes/push.md); rhc-s, rhc2-s: the slope profile "
        "(notes/slope.md)",
    )
    ap.add_argument("--scenario", choices=(*SCENARIOS, "all"), default="all")
    ap.add_argument("--json", type=Path, help="write all outcomes as JSON here")
    ap.add_argument("--out", type=Path, default=Path("out"), help="directory of the figures (default out/)")
    ap.add_argument("--steps", type=positive_int, default=15, help="steps per run (default 15)")
    ap.add_argument(
        "--tol", type=positive_float, default=1e-3, help="recovery tolerance on the section state"
    )
    ap.add_argument(
        "--torque-limit", type=positive_float, default=150.0, help="torque limit for the pushes (N m)"
    )
    ap.add_argument(
        "--resolution", type=positive_float, default=0.5, help="bisection resolution of the pushes (N s)"
    )
    ap.add_argument("--max-push", type=positive_float, default=100.0, help="largest push tried (N s)")
    ap.add_argument("--points", nargs="+", choices=dist.PUSH_POINTS, default=list(dist.PUSH_POINTS))
    ap.add_argument(
        "--directions", nargs="+", choices=("forward", "backward"), default=["forward", "backward"]
    )
    ap.add_argument("--no-limited", action="store_true", help="skip the searches with the torque limit")
    ap.add_argument(
        "--push-start", type=positive_float, default=2.0, help="first push tried (N s, then doubled)"
    )
    ap.add_argument("--push-step", type=number(int, 0), default=0, help="step of the push (default 0)")
    ap.add_argument(
        "--push-time", type=positive_float, help="time of the push in its step (s, default mid-step)"
    )
    ap.add_argument(
        "--example-push", type=number(float, 0.0), default=5.0, help="push of the example figure (N s)"
    )
    ap.add_argument(
        "--mass-error",
        type=number(float, 0.0, 0.9),
        default=0.2,
        help="relative torso-mass error of the model",
    )
    ap.add_argument(
        "--slope-deg",
        type=number(float, 0.0, 44.0),
        nargs="+",
        default=[2.0],
        help="ground slope magnitudes (deg, default 2)",
    )
    ap.add_argument(
        "--noise", type=number(float, 0.0), nargs=2, default=(1e-3, 1e-2), metavar=("SIGMA_Q", "SIGMA_DQ")
    )
    ap.add_argument(
        "--tracking-frequency",
        type=positive_float,
        help="robust and noise variants: leg tracking natural frequency (rad/s, default the RHC's 30; "
        "noise variants 15)",
    )
    ap.add_argument(
        "--integrator",
        choices=("auto", "scipy", "compiled"),
        help="simulator integrator (lcw.hybrid.SimulationOptions.integrator; default: the simulator's)",
    )
    ap.add_argument(
        "--noise-seeds", type=positive_int, default=1, help="noise: runs per level, seeds 0..N-1 (default 1)"
    )
    ap.add_argument("--decisions", type=positive_int, help="RHC: decisions per step N_c")
    ap.add_argument(
        "--check-interval",
        type=number(float, 0.0),
        default=0.01,
        help="robust variants: tracking-error check interval (s, default 0.01)",
    )
    ap.add_argument(
        "--robust-parts",
        nargs="*",
        choices=profiles.ROBUST_PARTS,
        default=list(profiles.ROBUST_PARTS),
        help="robust variants: which robustness settings (default all; see notes/robustness.md)",
    )
    ap.add_argument(
        "--observer-gain",
        type=number(float, 0.0, 1.0, low_open=True),
        default=1.0,
        help="observer variants: gain in (0, 1] (default 1)",
    )
    ap.add_argument(
        "--disturbance-bound",
        type=positive_float,
        default=15.0,
        help="observer variants: bound on the estimated disturbance torque (N m, default 15)",
    )
    ap.add_argument(
        "--disturbance-rate",
        type=number(float, 0.0, low_open=True, allow_inf=True),
        default=0.5,
        help="observer variants: largest change of the estimate per decision (N m, default 0.5; inf: none)",
    )
    ap.add_argument(
        "--slope-rate",
        type=number(float, 0.0, low_open=True, allow_inf=True),
        default=0.5,
        help="slope variants: largest change of the estimate per decision (N m, default 0.5; inf: none)",
    )
    ap.add_argument(
        "--slope-median",
        action="store_true",
        help="slope variants: median filter on the estimate (RHCSettings.disturbance_median)",
    )
    ap.add_argument(
        "--slope-forces",
        action="store_true",
        help="slope variants: the tangential force of the predictions with the slope read from the estimate "
        "(RHCSettings.slope_forces)",
    )
    ap.add_argument(
        "--torso-mass-rate",
        type=positive_float,
        default=0.5,
        help="adaptive variants: largest change of the torso-mass estimate per decision (kg, default 0.5)",
    )
    ap.add_argument(
        "--torso-mass-memory",
        type=number(float, 0.0, 0.999),
        default=0.9,
        help="adaptive variants: forgetting factor of the estimate's information in [0, 1) (default 0.9)",
    )
    ap.add_argument(
        "--estimate-gain",
        type=number(float, 0.0, 1.0),
        default=0.3,
        help="noise variants: fraction of the torso innovation the state estimate takes, in [0, 1] (default 0.3)",
    )
    ap.add_argument(
        "--midstep-torque-weight",
        type=number(float, 0.0),
        default=1.0,
        help="noise variants: torque-change weight rho of the decisions i >= 1 (default 1)",
    )
    ap.add_argument(
        "--first-torque-weight",
        type=number(float, 0.0),
        default=0.1,
        help="noise variants: torque-change weight rho of the first decision of a step (default 0.1)",
    )
    ap.add_argument(
        "--step-end-weight",
        type=positive_float,
        default=0.3,
        help="push variants rhc-p, rhc-pl: weight of the squared end parameters (per rad^2 and (rad/s)^2, "
        "default 0.3)",
    )
    ap.add_argument(
        "--next-step-weight",
        type=number(float, 0.0),
        default=1.0,
        help="push variants: weight of the linearized next-impact torso error (dimensionless, default 1)",
    )
    args = ap.parse_args(argv)

    def log(msg: str) -> None:
        print(msg, flush=True)

    walker = load_walker()
    names = tuple(
        dict.fromkeys(n for c in args.controller for n in (("hzd", "rhc") if c == "both" else (c,)))
    )
    scenarios = SCENARIOS if args.scenario == "all" else (args.scenario,)
    args.out.mkdir(parents=True, exist_ok=True)
    try:  # settings out of range (e.g. combinations the options' own ranges allow) -> a usage error
        specs = [make_spec(name, walker, args) for name in names]
    except (LcwError, ValueError) as e:
        ap.error(str(e))
    orbits, results = {}, {}
    tmp = tempfile.mkdtemp(prefix="lcw_disturb_")
    for name, spec in zip(names, specs, strict=True):
        t0 = time.perf_counter()
        orbit = find_fixed_point(StepMap(walker, lambda spec=spec: spec.builder(walker)), spec.z_guess)
        orbits[name] = orbit
        log(
            f"{spec.label}: orbit period {orbit.period:.4f} s, speed {orbit.speed:.4f} m/s, dominant multiplier "
            f"{orbit.dominant:.3g}, peak |u| {orbit.peak_torque.max():.1f} N m ({time.perf_counter() - t0:.0f} s)"
        )
        res: dict = {"orbit": orbit.as_dict()}
        if "push" in scenarios and args.push_time is not None and args.push_time >= orbit.period:
            ap.error(
                f"--push-time {args.push_time:g} s is not within a step of {spec.label} (period {orbit.period:.4f} s)"
            )
        if "push" in scenarios:
            res["push"] = push_search(walker, spec, orbit, args, log)
        if "model" in scenarios:
            res["model"] = []
            for f in (1.0 - args.mass_error, 1.0 + args.mass_error):
                o = dist.run_model_error(
                    walker,
                    spec.builder,
                    orbit.z,
                    f,
                    tmp,
                    steps=args.steps,
                    tol=args.tol,
                    options=sim_options(args),
                )
                res["model"].append(o.as_dict())
                log(
                    f"  {o.scenario}: {fmt_outcome(o)}; orbit moves by {o.extra.get('orbit_offset', math.nan):.3f}, "
                    f"speed {o.extra.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
                )
        if "slope" in scenarios:
            res["slope"] = []
            for deg, sgn in ((d, sg) for d in args.slope_deg for sg in (1.0, -1.0)):
                o = dist.run_slope(
                    spec.builder,
                    orbit.z,
                    sgn * math.radians(deg),
                    model=walker,
                    steps=args.steps,
                    tol=args.tol,
                    options=sim_options(args),
                )
                res["slope"].append(o.as_dict())
                log(
                    f"  {o.scenario}: {fmt_outcome(o)}; speed {o.extra.get('orbit_speed_m_per_s', math.nan):.3f} m/s"
                    + ("" if o.recovered else f" ({o.message})")
                )
        if "noise" in scenarios:
            res["noise"] = []
            for scale, seed in ((sc, sd) for sc in (1.0, 3.0) for sd in range(args.noise_seeds)):
                o = dist.run_noise(
                    walker,
                    spec.builder,
                    orbit.z,
                    scale * args.noise[0],
                    scale * args.noise[1],
                    steps=args.steps,
                    seed=seed,
                    options=sim_options(args),
                )
                res["noise"].append(o.as_dict())
                log(
                    f"  {o.scenario}: {'walks' if o.recovered else o.status} {o.steps_taken} steps, peak "
                    f"{o.peak_torque:.0f} N m, section error max {o.extra['max_section_error']:.3f}, rms "
                    f"{o.extra['rms_section_error']:.3f}"
                )
        results[name] = res

    # ---- tables
    print()
    header = "| scenario | " + " | ".join(s.label for s in specs) + " |"
    sep = "|---" * (len(specs) + 1) + "|"
    if "push" in scenarios:
        print(
            "Largest push recovered (N s, horizontal impulse at mid-step; in parentheses: with |u| <= "
            f"{args.torque_limit:g} N m)\n"
        )
        print(header)
        print(sep)
        for point in args.points:
            for word in args.directions:
                cells = []
                for s in specs:
                    r = results[s.name]["push"]
                    lim = r.get(f"{point}_{word}_within_torque_limit")
                    cells.append(
                        f"{r[f'{point}_{word}']['largest_recovered_Ns']:.1f} "
                        + ("" if lim is None else f"({lim['largest_recovered_Ns']:.1f})")
                    )
                print(f"| {point}, {word} | " + " | ".join(cells) + " |")
        print()
    for key in ("model", "slope", "noise"):
        if key not in scenarios:
            continue
        print(header)
        print(sep)
        for i in range(len(results[specs[0].name][key])):
            scen = results[specs[0].name][key][i]["scenario"]
            cells = []
            for s in specs:
                d = results[s.name][key][i]
                if key == "noise":
                    cells.append(
                        f"{'walks' if d['recovered'] else '**' + d['status'] + '**'}, error max "
                        f"{d['max_section_error']:.3f}, peak {d['peak_torque_Nm']:.0f} N m"
                    )
                elif d["recovered"]:
                    cells.append(
                        f"new orbit in {d['steps_to_recover']} steps, {d.get('orbit_speed_m_per_s', 0):.2f} "
                        f"m/s, peak {d['peak_torque_Nm']:.0f} N m"
                    )
                else:
                    cells.append(
                        f"**{d['status']}** (step {d['steps_taken']}), peak {d['peak_torque_Nm']:.0f} N m"
                    )
            print(f"| {scen} | " + " | ".join(cells) + " |")
        print()
    figures = []
    if "push" in scenarios:
        figures.append(push_bars(results, specs, args, args.out))
        figures.append(example_pushes(walker, specs, orbits, args, args.out))
        print("figures: " + ", ".join(figures))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        report = {
            "results": results,
            "figures": figures,
            "settings": {k: (str(v) if isinstance(v, Path) else v) for k, v in vars(args).items()},
            "machine": machine_info(),
        }
        args.json.write_text(json.dumps(report, indent=1, default=float))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
