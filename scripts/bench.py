"""Benchmarks on one core: realtime factor, decision time, nonlinear vs QP, model call cost, profile.

    python scripts/bench.py [--json PATH] [--steps N] [--decisions N_c] [--nonlinear-states N] [--no-pin]
                            [--controller NAME] [--set PATH=VALUE]

- realtime_factor: simulated time / wall time of an N-step (default 30) closed-loop walk, RHC (from its
  orbit with the torso off by (0.005 rad, 0.03 rad/s), so that the decisions have work to do) and HZD (on the
  compiled path, and on the SciPy path for comparison);
- decision_time_median_s / _p95_s: wall time of one RHC decision (prediction + linearization + QP);
  decision_time_over_paper_rhc (for any other RHC): the median over that of the paper's RHC (``rhc``) on the
  same walk, the two walks alternating in the same process (``--ratio-rounds``, 5), the median of the rounds'
  ratios;
- nonlinear_vs_qp_time_ratio: eq. (20) solved by scipy's SLSQP on the nonlinear prediction (the same
  objective, bounds and sampled torque/contact constraints; gradients from the prediction's sensitivities,
  and a variant with scipy's own finite differences, both from P = 0, and a third started from the P the
  RHC's decision starts from) on the decision states of the walk, stopped as soon as it is as accurate as
  the RHC's decision, over the RHC decision time; with the accuracy of both;
- model calls: Pinocchio (lcw.model.Walker) against the closed-form model (lcw.model.closed_form), us per call;
- prediction: one torso prediction psi+ with sensitivities (eqs. 18-19) over a whole step,
  on the compiled backend against the Pinocchio reference implementation (lcw.planning.prediction), us per call;
- engines: the same walk on lcw's rigid simulator and on MuJoCo (lcw.engines), the realtime factor of each
  side by side, and the cost of one bare MuJoCo step;
- profile: cProfile of a 3-step RHC walk, the own time by component. Boost.Python functions (Pinocchio,
  ProxSuite) are invisible to cProfile: their time is in the own time of the lcw function calling them
  (the model-call table gives their cost per call).
- sweeps (``--sweeps``, instead of the above, on all cores): a 20-case basin sweep (lcw.experiments.campaign)
  in this process, on a Dask LocalCluster of 1 and of 2 worker processes, each started cold (the workers
  import lcw and build their walker and controller) and again warm; the speed-up of 2 workers over 1, the
  overhead of Dask over the in-process loop, the workers' time outside the cases (scheduling, transfers,
  idle: 1 - the cases' summed wall times / (workers x the sweep's wall time)), and the cost of a case with
  and without the per-process cache.
- with ``--family``: the gait family (lcw.gait.gait_family) built cold into an empty cache directory and then
  loaded from it, wall time of each (``--family-only``: only that).
The process pins itself to core 0 (like ``taskset -c 0``) unless --no-pin or --sweeps. No result is asserted. The CPU is
printed and written with every timing: absolute times are only comparable on the same machine; compare ratios
measured side by side in one run. With ``--controller hzd`` only the HZD walks are timed (the RHC's decision
and solver measurements do not apply).
"""

from __future__ import annotations

import argparse
import cProfile
import math
import os
import pstats
import sys
import time
import timeit
from pathlib import Path

import numpy as np

from lcw.analysis.section import from_section
from lcw.experiments.cli import add_controller_arguments, controller_spec, number, positive_int, write_json
from lcw.experiments.machine import git_revision, machine_info, pin_to_one_core
from lcw.experiments.registry import controller
from lcw.model import constrained_impact, load_walker
from lcw.model.closed_form import ClosedFormWalker
from lcw.sim import SimulationOptions, simulate


# ---------------------------------------------------------------------- model calls
def model_call_costs(walker, repeat: int = 3, number: int = 2000) -> list[dict]:
    cf = ClosedFormWalker(walker.params)
    rng = np.random.default_rng(0)
    q = rng.uniform(-0.4, 0.4, 3)
    dq = rng.uniform(-1.0, 1.0, 3)
    u = rng.uniform(-50, 50, 2)
    dqe = np.concatenate([dq, [0.0, 0.0]])
    cases = [
        ("M(q)", lambda: walker.mass_matrix(q), lambda: cf.mass_matrix(q)),
        ("N + G", lambda: walker.bias(q, dq), lambda: cf.bias(q, dq)),
        (
            "forward dynamics",
            lambda: walker.forward_dynamics(q, dq, u),
            lambda: cf.forward_dynamics(q, dq, u),
        ),
        ("M_e(q)", lambda: walker.extended_mass_matrix(q), lambda: cf.extended_mass_matrix(q)),
        ("J_2(q)", lambda: walker.swing_foot_jacobian(q), lambda: cf.swing_foot_jacobian(q)),
        (
            "impact (eq. 7)",
            lambda: walker.impact(q, dq),
            lambda: constrained_impact(cf.extended_mass_matrix(q), cf.swing_foot_jacobian(q), dqe),
        ),
    ]
    rows = []
    for name, f_pin, f_cf in cases:
        t_pin = min(timeit.repeat(f_pin, repeat=repeat, number=number)) / number
        t_cf = min(timeit.repeat(f_cf, repeat=repeat, number=number)) / number
        rows.append(
            {"call": name, "pinocchio_us": 1e6 * t_pin, "closed_form_us": 1e6 * t_cf, "ratio": t_pin / t_cf}
        )
    return rows


def prediction_costs(walker, repeat: int = 5) -> list[dict]:
    """One prediction over a whole step (first decision, n_p = 4 sensitivities), per backend."""
    from lcw.gait import design_gait
    from lcw.planning import PredictorSettings, ReferenceFamily, make_predictor

    gait = design_gait(walker)
    p = np.array([0.02, -0.03, 0.2, -0.1])
    a0 = np.array([1.0, -2.0])
    ref = ReferenceFamily().build(
        0.0, gait.step_time, gait.q_plus[:2], gait.dq_plus[:2], a0, gait.z2_final, gait.dz2_final, p
    )
    torso = np.array([gait.q_plus[2] + 0.01, gait.dq_plus[2] - 0.05])
    rows = []
    for backend, calls in (("compiled", 200), ("pinocchio", 10)):
        pr = make_predictor(walker, PredictorSettings(max_step=0.01, backend=backend))
        pr.predict(ref, torso)  # compile / warm up
        t = min(timeit.repeat(lambda pr=pr: pr.predict(ref, torso), repeat=repeat, number=calls)) / calls
        rows.append({"backend": backend, "rk4_steps": pr.steps_for(ref.eta)[0], "us_per_call": 1e6 * t})
    return rows


# ---------------------------------------------------------------------- RHC decision capture
def capture_decisions(ctrl) -> list[tuple]:
    """Record the problem and the start P of every decision of the RHC ``ctrl`` (for the nonlinear re-solve)."""
    captured: list[tuple] = []
    ctrl.on_decision.append(lambda problem, P0: captured.append((problem, np.array(P0, dtype=float))))
    return captured


def nonlinear_decision(
    problem, P0: np.ndarray, target_error: float, use_gradient: bool, warm: bool = False
) -> dict:
    """Solve eq. (20) of one captured decision problem with SLSQP on the nonlinear (horizon) prediction: the
    same objective (weighted torso error after the horizon's last impact, plus the RHC's regularization; not
    the RHC's torque-change penalty, which only makes the RHC's problem harder), bounds on P and sampled
    torque and contact constraints; started from P = 0, or (``warm``) from the P the RHC's decision started
    from (the plan in force)."""
    from scipy.optimize import minimize

    w = problem.target.weights
    target = problem.target.target
    n = problem.horizon.dimension
    reg = problem.regularization
    bounds = [(-b, b) for b in problem.box.bound]
    u_max, mu = problem.limits.u_max, problem.limits.mu
    cache: dict = {}

    def pred(P):
        key = P.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = problem.predict(P)
        return cache[key]

    def err(pr) -> float:
        return problem.error(pr)

    def fun(P):
        pr = pred(P)
        if pr.fell:
            return 1e6
        e = pr.torso_plus[-1] - target
        return float(np.sum(w * e**2) / np.sum(w) + reg @ (P * P))

    def jac(P):
        pr = pred(P)
        e = pr.torso_plus[-1] - target
        return 2.0 * (w * e) @ pr.jacobians[-1][:, :n] / np.sum(w) + 2.0 * reg * P

    def cons(P):
        pr = pred(P)
        u, F = pr.sample_u, pr.sample_force
        if pr.fell or not u.size:
            return -np.ones(7)
        return np.concatenate(
            [
                u_max - u[:, 0],
                u_max + u[:, 0],
                u_max - u[:, 1],
                u_max + u[:, 1],
                F[:, 1],
                mu * F[:, 1] - F[:, 0],
                mu * F[:, 1] + F[:, 0],
            ]
        )

    def cons_jac(P):
        pr = pred(P)
        du, dF = pr.sample_du[:, :, :n], pr.sample_dforce[:, :, :n]
        return np.vstack(
            [
                -du[:, 0],
                du[:, 0],
                -du[:, 1],
                du[:, 1],
                dF[:, 1],
                mu * dF[:, 1] - dF[:, 0],
                mu * dF[:, 1] + dF[:, 0],
            ]
        )

    best = {"error": math.inf}

    def callback(P):
        e = err(pred(P))
        best["error"] = min(best["error"], e)
        if e <= target_error:
            raise StopIteration

    constraint = {"type": "ineq", "fun": cons}
    if use_gradient:
        constraint["jac"] = cons_jac
    P0 = np.array(P0, dtype=float) if warm else np.zeros(n)
    best["error"] = err(pred(P0))
    t0 = time.perf_counter()
    nfev = 0
    if best["error"] > target_error:
        try:
            r = minimize(
                fun,
                P0,
                jac=jac if use_gradient else None,
                method="SLSQP",
                bounds=bounds,
                constraints=[constraint],
                options={"ftol": 1e-16, "maxiter": 200},
                callback=callback,
            )
            nfev = int(r.nfev)
            best["error"] = min(best["error"], err(pred(r.x)))
        except StopIteration:
            pass
    wall = time.perf_counter() - t0
    return {
        "wall_time_s": wall,
        "error": best["error"],
        "reached": best["error"] <= target_error,
        "nfev": nfev,
    }


def rhc_walk(walker, spec, steps: int, offset: float, rate: float) -> tuple[dict, object, object, list]:
    ctrl = spec.build(walker)
    captured = capture_decisions(ctrl)
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    t0 = time.perf_counter()
    res = simulate(walker, ctrl, q, dq, steps)
    wall = time.perf_counter() - t0
    dec = np.array([d.wall_time for d in ctrl.decisions])
    return (
        {
            "status": res.status,
            "steps": len(res.steps),
            "simulated_s": res.duration,
            "wall_s": wall,
            "realtime_factor": res.duration / wall,
            "decisions": int(dec.size),
            "decision_time_median_s": float(np.median(dec)),
            "decision_time_p95_s": float(np.percentile(dec, 95)),
            "decision_time_max_s": float(dec.max()),
            "decision_wall_fraction": float(dec.sum() / wall),
        },
        res,
        ctrl,
        captured,
    )


def decision_ratio(walker, spec, args) -> dict:
    """The median decision time of ``spec`` over that of the paper's RHC on the same walk, the two walks
    alternating for ``args.ratio_rounds`` rounds, so that both see the same load: each round's medians, and
    the median of the rounds' ratios (``ratio``)."""
    paper = controller("rhc", walker)
    mine, theirs, walks = [], [], []
    for _ in range(args.ratio_rounds):
        mine.append(
            rhc_walk(walker, spec, args.steps, args.torso_offset, args.torso_rate)[0][
                "decision_time_median_s"
            ]
        )
        walks.append(rhc_walk(walker, paper, args.steps, args.torso_offset, args.torso_rate)[0])
        theirs.append(walks[-1]["decision_time_median_s"])
    return {
        "median_s": mine,
        "paper_median_s": theirs,
        "ratio": float(np.median(np.array(mine) / np.array(theirs))),
        "paper_walks": walks,
    }


def hzd_walk(walker, spec, steps: int, integrator: str = "auto") -> dict:
    """An N-step HZD walk from the orbit guess; ``integrator`` "auto" takes the compiled path
    (:class:`lcw.baselines.hzd.HZDLaw`), "scipy" the SciPy path. A 1-step walk first loads the Numba cache."""
    q, dq = from_section(spec.z_guess)
    opts = SimulationOptions(integrator=integrator)
    simulate(walker, spec.build(walker), q, dq, 1, opts)
    t0 = time.perf_counter()
    res = simulate(walker, spec.build(walker), q, dq, steps, opts)
    wall = time.perf_counter() - t0
    return {
        "status": res.status,
        "steps": len(res.steps),
        "simulated_s": res.duration,
        "wall_s": wall,
        "realtime_factor": res.duration / wall,
        "integrator": integrator,
        "compiled_segments": res.stats["compiled_segments"],
        "scipy_segments": res.stats["scipy_segments"],
    }


# ---------------------------------------------------------------------- profile
COMPONENTS = (
    (
        "prediction (RK4 + sensitivities)",
        ("lcw/planning/prediction/", "lcw/planning/horizon.py", "lcw/kernels/"),
    ),
    ("reference family", ("lcw/planning/reference.py",)),
    ("QP (ProxSuite + rows)", ("lcw/rhc/qp.py", "lcw/rhc/terms.py", "lcw/rhc/problem.py", "proxsuite")),
    ("RHC decision logic", ("lcw/rhc/", "lcw/gait/")),
    ("tracking (IO linearization)", ("lcw/planning/tracking.py",)),
    ("stance dynamics / model", ("lcw/model/",)),
    ("simulator (SciPy or compiled integrator)", ("lcw/sim/", "scipy/integrate")),
    ("NumPy", ("numpy",)),
)


def profile_rhc(walker, spec, steps: int, offset: float, rate: float) -> dict:
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    ctrl = spec.build(walker)
    prof = cProfile.Profile()
    prof.enable()
    simulate(walker, ctrl, q, dq, steps)
    prof.disable()
    st = pstats.Stats(prof)
    total = sum(v[2] for v in st.stats.values())  # tottime
    by = dict.fromkeys([c[0] for c in COMPONENTS] + ["other Python"], 0.0)
    for (fname, _line, func), (_cc, _nc, tt, _ct, _callers) in st.stats.items():
        where = f"{fname}:{func}"
        for comp, keys in COMPONENTS:
            if any(k in where for k in keys):
                by[comp] += tt
                break
        else:
            if fname == "~" and "numpy" in func:
                by["NumPy"] += tt
            else:
                by["other Python"] += tt
    top = sorted(st.stats.items(), key=lambda kv: -kv[1][2])[:15]
    return {
        "steps": steps,
        "total_s": total,
        "by_component_s": by,
        "top_functions": [
            {"function": f"{Path(k[0]).name}:{k[1]}:{k[2]}", "tottime_s": v[2], "calls": v[1]} for k, v in top
        ],
    }


def family_timings(walker) -> dict:
    """Wall time (and the process's CPU time) of the gait family built cold (an empty cache directory), and the
    wall time of loading it from the cache."""
    import tempfile

    from lcw.gait import gait_family

    with tempfile.TemporaryDirectory() as cache:
        t0, c0 = time.perf_counter(), time.process_time()
        built = gait_family(walker, cache_dir=cache)
        t1, c1 = time.perf_counter(), time.process_time()
        loaded = gait_family(walker, cache_dir=cache)
        t2 = time.perf_counter()
    same = [m.gait.torso_post.tolist() for m in built.members] == [
        m.gait.torso_post.tolist() for m in loaded.members
    ]
    return {
        "members": len(built.members),
        "speed_range": list(built.speed_range),
        "cold_s": t1 - t0,
        "cold_cpu_s": c1 - c0,
        "cached_s": t2 - t1,
        "cold_over_cached": (t1 - t0) / (t2 - t1),
        "loaded_equals_built": same,
    }


# ---------------------------------------------------------------------- MuJoCo engine
def engine_walks(walker, spec, steps: int, offset: float, rate: float) -> dict | None:
    """The same walk (controller, start, steps) on lcw's rigid simulator and on MuJoCo (lcw.engines, default
    settings: 1 ms step, 1 kHz control), with each engine's realtime factor (simulated time up to the run's
    end / wall time; the MuJoCo walk may end early, see docs/howto/mujoco.md), and the cost of one bare MuJoCo step. None
    without the mujoco package."""
    try:
        import mujoco

        from lcw.engines import MujocoEngine, MujocoWalker
    except ImportError:
        return None
    from lcw.experiments import WalkOptions, run_walk

    options = WalkOptions(steps=steps, torso_offset=offset, torso_rate=rate)
    out = {}
    for name, engine in (("lcw", None), ("mujoco", MujocoEngine())):
        rep = run_walk(spec, walker, options, engine=engine)
        simulated = float(rep.result.trajectory.t[-1]) if len(rep.result.trajectory.t) else 0.0
        out[name] = {
            "status": rep.result.status,
            "steps": len(rep.rows),
            "simulated_s": simulated,
            "wall_s": rep.wall_time,
            "realtime_factor": simulated / rep.wall_time,
        }
    mw = MujocoWalker(walker)
    data = mw.new_data()
    q, dq = from_section(spec.z_guess)
    mw.set_state(data, q, dq)
    n = 2000
    t_step = min(timeit.repeat(lambda: mujoco.mj_step(mw.model, data), repeat=3, number=n)) / n
    out["mj_step_us"] = 1e6 * t_step
    out["mujoco_version"] = mujoco.__version__
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    add_controller_arguments(ap)
    ap.add_argument("--json", type=Path)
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
        "--family", action="store_true", help="also time the gait family, cold and cached (minutes)"
    )
    ap.add_argument("--family-only", action="store_true", help="only time the gait family, cold and cached")
    args = ap.parse_args(argv)
    if args.sweeps:
        return sweep_benchmarks(ap, args)
    walker = load_walker()
    spec = controller_spec(ap, args, walker)
    hzd = spec if spec.name == "hzd" else controller("hzd", walker)  # the baseline is always timed
    pinned = False if args.no_pin else pin_to_one_core(0)
    machine = machine_info()
    print(
        f"machine: {machine['cpu']}, {machine['logical_cpus']} logical CPUs, "
        f"{'pinned to core 0' if pinned else 'not pinned'}; Python {machine['python']}, "
        f"Pinocchio {machine['pinocchio']}, ProxSuite {machine['proxsuite']}, SciPy {machine['scipy']}; "
        f"lcw {git_revision()}",
        flush=True,
    )
    report: dict = {"machine": machine, "pinned_core0": pinned, "revision": git_revision()}
    if args.family or args.family_only:
        print("gait family, cold (empty cache) and cached ...", flush=True)
        report["gait_family"] = fam = family_timings(walker)
        print(
            f"  {fam['members']} orbits, {fam['speed_range'][0]:.2f}-{fam['speed_range'][1]:.2f} m/s: cold "
            f"{fam['cold_s']:.1f} s ({fam['cold_cpu_s']:.1f} s of CPU), cached {1e3 * fam['cached_s']:.0f} ms ({fam['cold_over_cached']:.0f}x); "
            f"loaded = built: {fam['loaded_equals_built']} (CPU: {machine['cpu']})",
            flush=True,
        )
        if args.family_only:
            if args.json:
                write_json(args.json, report)
            return 0

    print("model calls (us per call, best of 3 x 2000):", flush=True)
    calls = model_call_costs(walker)
    report["model_calls"] = calls
    print("| call | Pinocchio (us) | closed form (us) | ratio |\n|---|---|---|---|")
    for r in calls:
        print(f"| {r['call']} | {r['pinocchio_us']:.1f} | {r['closed_form_us']:.1f} | {r['ratio']:.2f} |")

    preds = prediction_costs(walker)
    report["prediction_calls"] = preds
    print(
        "\none prediction psi+ with 4 sensitivities over a 0.8 s step:\n| backend | RK4 steps | us per call |"
    )
    print("|---|---|---|")
    for r in preds:
        print(f"| {r['backend']} | {r['rk4_steps']} | {r['us_per_call']:.0f} |")
    print(f"  compiled / Pinocchio: {preds[1]['us_per_call'] / preds[0]['us_per_call']:.0f}x faster")

    summary: dict = {}
    print(f"\nHZD walk, {args.steps} steps ...", flush=True)
    report["hzd_walk"] = hzd_walk(walker, hzd, args.steps)
    print(f"  {report['hzd_walk']}")
    report["hzd_walk_scipy"] = hzd_walk(walker, hzd, args.steps, "scipy")
    print(f"  {report['hzd_walk_scipy']}")
    summary["hzd_realtime_factor"] = report["hzd_walk"]["realtime_factor"]
    summary["hzd_realtime_factor_scipy"] = report["hzd_walk_scipy"]["realtime_factor"]
    if spec.name != "hzd":
        summary.update(rhc_benchmarks(walker, spec, args, report))
    if spec.name not in ("hzd", "rhc"):
        print(
            f"\n{spec.name} and the paper's RHC (rhc), the same walk alternating, {args.ratio_rounds} rounds, "
            "for the ratio of decision times ...",
            flush=True,
        )
        report["decision_ratio"] = ratio = decision_ratio(walker, spec, args)
        report["paper_rhc_walk"] = ratio["paper_walks"][0]
        for k, (mine, paper) in enumerate(zip(ratio["median_s"], ratio["paper_median_s"], strict=True)):
            print(f"  round {k + 1}: {1e3 * mine:.2f} ms / {1e3 * paper:.2f} ms = {mine / paper:.2f}")
        summary["decision_time_over_paper_rhc"] = ratio["ratio"]
    print(f"\nthe same walk on lcw's rigid simulator and on MuJoCo, {args.steps} steps ...", flush=True)
    engines = engine_walks(walker, spec, args.steps, args.torso_offset, args.torso_rate)
    if engines is None:
        print('  (mujoco not installed: pip install -e ".[mujoco]")')
    else:
        report["engines"] = engines
        for name in ("lcw", "mujoco"):
            e = engines[name]
            print(
                f"  {name}: {e['steps']} steps ({e['status']}), {e['simulated_s']:.2f} s simulated in "
                f"{e['wall_s']:.2f} s, realtime factor {e['realtime_factor']:.2f}"
            )
        summary["mujoco_realtime_factor"] = engines["mujoco"]["realtime_factor"]
        summary["mujoco_vs_rigid_realtime_ratio"] = (
            engines["mujoco"]["realtime_factor"] / engines["lcw"]["realtime_factor"]
        )
        print(f"  one bare mj_step: {engines['mj_step_us']:.1f} us (MuJoCo {engines['mujoco_version']})")
    report.update(summary)
    print("\n| metric | value | goal |\n|---|---|---|")
    if "realtime_factor" in summary:
        print(
            f"| realtime factor, {spec.name}, {args.steps} steps | {summary['realtime_factor']:.2f} | >= 50 |"
        )
        print(f"| decision time median | {1e3 * summary['decision_time_median_s']:.2f} ms | <= 1 ms |")
        print(f"| decision time p95 | {1e3 * summary['decision_time_p95_s']:.2f} ms | |")
        print(f"| nonlinear (SLSQP) / QP time | {summary['nonlinear_vs_qp_time_ratio']:.1f} | >= 10 |")
    if "decision_time_over_paper_rhc" in summary:
        print(
            f"| decision time median, {spec.name} / rhc, same run | {summary['decision_time_over_paper_rhc']:.2f} | <= 2 |"
        )
    if "hzd_realtime_factor" in summary:
        print(f"| realtime factor, HZD | {summary['hzd_realtime_factor']:.2f} | |")
        print(
            f"| realtime factor, HZD, SciPy path (integrator scipy) | {summary['hzd_realtime_factor_scipy']:.2f} | |"
        )
    if "mujoco_realtime_factor" in summary:
        print(
            f"| realtime factor, {spec.name} on MuJoCo (1 kHz control) | {summary['mujoco_realtime_factor']:.2f} | |"
        )
        print(
            f"| MuJoCo / rigid realtime factor, same run | {summary['mujoco_vs_rigid_realtime_ratio']:.3f} | |"
        )
    return _finish(args, report, machine)


def _finish(args, report: dict, machine: dict) -> int:
    """The CPU line and the JSON."""
    print(f"(CPU: {machine['cpu']}, {machine['logical_cpus']} logical CPUs)")
    if args.json:
        write_json(args.json, report)
        print(f"wrote {args.json}")
    return 0


def rhc_benchmarks(walker, spec, args, report: dict) -> dict:
    """The RHC's walk, its decisions against SLSQP, and its profile; returns the summary numbers."""
    report["controller"] = {"name": spec.name, "label": spec.label}
    print(
        f"\n{spec.label} walk, {args.steps} steps, from the orbit with the torso off by "
        f"({args.torso_offset} rad, {args.torso_rate} rad/s) ...",
        flush=True,
    )
    walk, _res, ctrl, captured = rhc_walk(walker, spec, args.steps, args.torso_offset, args.torso_rate)
    report["rhc_walk"] = walk
    print(f"  {walk}")

    print(f"\nnonlinear (SLSQP) vs QP on {args.nonlinear_states} decision states ...", flush=True)
    decisions = ctrl.decisions
    idx = np.linspace(0, min(len(decisions), len(captured)) - 1, args.nonlinear_states).round().astype(int)
    rows = []
    for i in idx:
        d = decisions[i]
        problem, P0 = captured[i]
        if abs(problem.base.t0 - d.t) >= 1e-12:
            raise RuntimeError("decision records and captured problems are out of step")
        target = max(d.predicted_error, 1e-12) * (1 + 1e-9)
        row = {
            "decision": int(i),
            "first": problem.first,
            "rhc_time_s": d.wall_time,
            "rhc_error": d.predicted_error,
        }
        for key, grad, warm in (
            ("slsqp_grad", True, False),
            ("slsqp_fd", False, False),
            ("slsqp_warm", True, True),
        ):
            r = nonlinear_decision(problem, P0, target, grad, warm)
            row.update(
                {
                    f"{key}_time_s": r["wall_time_s"],
                    f"{key}_error": r["error"],
                    f"{key}_reached": r["reached"],
                }
            )
        rows.append(row)
    rhc_t = np.array([r["rhc_time_s"] for r in rows])
    nl = {}
    for key in ("slsqp_grad", "slsqp_fd", "slsqp_warm"):
        t = np.array([r[f"{key}_time_s"] for r in rows])
        nl[key] = {
            "time_median_s": float(np.median(t)),
            "ratio_of_medians": float(np.median(t) / np.median(rhc_t)),
            "ratio_median": float(np.median(t / rhc_t)),
            "reached_rhc_accuracy": int(sum(r[f"{key}_reached"] for r in rows)),
            "error_median": float(np.median([r[f"{key}_error"] for r in rows])),
        }
    report["nonlinear_vs_qp"] = {
        "states": rows,
        "rhc_time_median_s": float(np.median(rhc_t)),
        "rhc_error_median": float(np.median([r["rhc_error"] for r in rows])),
        **nl,
    }
    report["nonlinear_vs_qp_time_ratio"] = nl["slsqp_grad"]["ratio_of_medians"]
    print(
        f"  RHC decision median {1e3 * np.median(rhc_t):.2f} ms, predicted error median "
        f"{report['nonlinear_vs_qp']['rhc_error_median']:.2e}"
    )
    for key, label in (
        ("slsqp_grad", "SLSQP, sensitivities"),
        ("slsqp_fd", "SLSQP, finite differences"),
        ("slsqp_warm", "SLSQP, sensitivities, from the RHC's start"),
    ):
        v = nl[key]
        print(
            f"  {label}: median {1e3 * v['time_median_s']:.2f} ms, ratio {v['ratio_of_medians']:.1f}, "
            f"reached the RHC's accuracy on {v['reached_rhc_accuracy']}/{len(rows)}, error median {v['error_median']:.2e}"
        )

    print(f"\nprofile of a {args.profile_steps}-step RHC walk ...", flush=True)
    prof = profile_rhc(walker, spec, args.profile_steps, args.torso_offset, args.torso_rate)
    report["profile"] = prof
    for comp, tt in sorted(prof["by_component_s"].items(), key=lambda kv: -kv[1]):
        print(f"  {comp:42s} {tt:7.2f} s  {100 * tt / prof['total_s']:5.1f}%")
    print("  top functions by own time:")
    for f in prof["top_functions"][:10]:
        print(f"    {f['tottime_s']:7.3f} s  {f['calls']:8d} calls  {f['function']}")

    return {
        "realtime_factor": walk["realtime_factor"],
        "decision_time_median_s": walk["decision_time_median_s"],
        "decision_time_p95_s": walk["decision_time_p95_s"],
        "nonlinear_vs_qp_time_ratio": report["nonlinear_vs_qp_time_ratio"],
    }


# ---------------------------------------------------------------------- sweeps
def sweep_benchmarks(ap, args) -> int:
    """The 20-case basin sweep in this process and on 1 and 2 Dask workers (module doc)."""
    import logging

    from distributed import LocalCluster

    from lcw.experiments.campaign import Sweep, SweepOptions, chunk_size
    from lcw.experiments.cases import ControllerRef, clear_caches, shared_walker
    from lcw.experiments.grids import basin_cases
    from lcw.experiments.walk import walk_orbit

    machine = machine_info()
    print(
        f"machine: {machine['cpu']}, {machine['logical_cpus']} logical CPUs, affinity {machine['affinity']}; "
        f"lcw {git_revision()}; load average {os.getloadavg()[0]:.2f} (other jobs on the cores slow the "
        "workers down)",
        flush=True,
    )
    load = [os.getloadavg()[0]]
    ref = ControllerRef(args.controller, args.decisions, tuple(args.overrides))
    t0 = time.perf_counter()
    spec = ref.warm()
    setup_in_process = time.perf_counter() - t0
    centre = walk_orbit(spec, shared_walker()).z
    cases = basin_cases(
        ref, centre, np.linspace(-0.005, 0.005, 5), np.linspace(-0.03, 0.03, 4), args.sweep_steps
    )
    report: dict = {
        "machine": machine,
        "revision": git_revision(),
        "controller": spec.name,
        "cases": len(cases),
        "steps_per_case": args.sweep_steps,
        "setup_in_process_s": setup_in_process,
    }

    def timed(options: SweepOptions, repeat: int = 1) -> tuple[float, list]:
        """The fastest of ``repeat`` new sweeps of the cases (a sweep runs each case once), each timed from
        connecting to its last row."""
        best, rows = math.inf, []
        for _ in range(repeat):
            t = time.perf_counter()
            with Sweep(options) as sweep:
                got = sweep.run(cases)
            if time.perf_counter() - t < best:
                best, rows = time.perf_counter() - t, got
        return best, rows

    def busy(rows: list, seconds: float, workers: int) -> float:
        """The fraction of the workers' time spent inside the cases (the rest: scheduling, transfers, idle)."""
        return sum(r["wall_time_s"] for r in rows) / (workers * seconds)

    quiet = SweepOptions(progress=False)
    t_local, rows_local = timed(quiet, args.sweep_repeat)
    report["in_process_busy"] = busy(rows_local, t_local, 1)
    print(
        f"in this process: {t_local:.2f} s for {len(cases)} cases ({t_local / len(cases):.3f} s per case; setup "
        f"before {setup_in_process:.2f} s); {100 * report['in_process_busy']:.1f} % of it inside the cases",
        flush=True,
    )
    # a case's cost with and without the per-process cache (walker, controller, gait, loaded kernels)
    few = cases[:3]
    t = time.perf_counter()
    for c in few:
        clear_caches()
        Sweep(quiet).run([c])
    t_cold_case = (time.perf_counter() - t) / len(few)
    t = time.perf_counter()
    for c in few:
        Sweep(quiet).run([c])
    t_warm_case = (time.perf_counter() - t) / len(few)
    print(
        f"one case: {t_cold_case:.3f} s building the walker and the controller first, {t_warm_case:.3f} s "
        f"from the per-process cache ({t_cold_case / t_warm_case:.1f}x)",
        flush=True,
    )
    report.update(
        {"in_process_s": t_local, "case_without_cache_s": t_cold_case, "case_with_cache_s": t_warm_case}
    )
    runs = {}
    for n in (1, 2):
        t = time.perf_counter()
        with LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            dashboard_address=None,
            silence_logs=logging.CRITICAL,
        ) as cluster:
            t_start = time.perf_counter() - t
            on_cluster = SweepOptions(scheduler=cluster.scheduler_address, progress=False)
            t_cold, _ = timed(on_cluster)
            t_warm, rows_warm = timed(on_cluster, args.sweep_repeat)
        same = all(_same_rows(a, b) for a, b in zip(rows_local, rows_warm, strict=True))
        runs[n] = {
            "cluster_start_s": t_start,
            "cold_s": t_cold,
            "warm_s": t_warm,
            "rows_as_in_process": same,
            "cases_per_task": chunk_size(len(cases), n),
            "busy": busy(rows_warm, t_warm, n),
            "case_time_mean_s": sum(r["wall_time_s"] for r in rows_warm) / len(cases),
        }
        print(
            f"{n} Dask worker{'s' * (n > 1)}: cluster start {t_start:.2f} s, first sweep {t_cold:.2f} s (workers "
            f"import lcw and build their caches), again {t_warm:.2f} s ({runs[n]['case_time_mean_s']:.3f} s per "
            f"case; {100 * runs[n]['busy']:.1f} % of the workers' time inside the cases); "
            f"{chunk_size(len(cases), n)} case(s) per task; rows as in this process: {same}",
            flush=True,
        )
    report["dask"] = runs
    load.append(os.getloadavg()[0])
    report["load_average_1min"] = load
    report["speedup_2_over_1_workers"] = runs[1]["warm_s"] / runs[2]["warm_s"]
    report["speedup_2_workers_over_in_process"] = t_local / runs[2]["warm_s"]
    report["dask_overhead_1_worker"] = runs[1]["warm_s"] / t_local - 1.0
    print("\n| metric | value |\n|---|---|")
    print(f"| speed-up, 2 workers over 1 (warm) | {report['speedup_2_over_1_workers']:.2f} |")
    print(f"| speed-up, 2 workers over this process | {report['speedup_2_workers_over_in_process']:.2f} |")
    print(
        f"| Dask overhead, 1 worker against this process (warm) | {100 * report['dask_overhead_1_worker']:+.1f} % |"
    )
    for n in (1, 2):
        print(
            f"| workers' time outside the cases, {n} worker{'s' * (n > 1)} | {100 * (1 - runs[n]['busy']):.1f} % |"
        )
    print(f"| this process's time outside the cases | {100 * (1 - report['in_process_busy']):.1f} % |")
    print(f"| a case without / with the per-process cache | {t_cold_case / t_warm_case:.1f}x |")
    print(f"| load average (1 min) at the start, at the end | {load[0]:.2f}, {load[1]:.2f} |")
    return _finish(args, report, machine)


def _same_rows(a: dict, b: dict) -> bool:
    """Equal but for the wall time (NaN equal to NaN)."""
    import json

    return json.dumps({k: v for k, v in a.items() if k != "wall_time_s"}, sort_keys=True) == json.dumps(
        {k: v for k, v in b.items() if k != "wall_time_s"}, sort_keys=True
    )


if __name__ == "__main__":
    sys.exit(main())
