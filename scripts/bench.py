"""Benchmarks on one core: realtime factor, decision time, nonlinear vs QP, model call cost, profile.

    python scripts/bench.py [--json PATH] [--steps N] [--decisions N_c] [--nonlinear-states N] [--no-pin]
                            [--controller rhc|rhc2]

- realtime_factor: simulated time / wall time of an N-step (default 30) closed-loop walk, RHC (from its
  orbit with the torso off by (0.005 rad, 0.03 rad/s), so that the decisions have work to do) and HZD (on the
  compiled path, and on the SciPy path for comparison);
- decision_time_median_s / _p95_s: wall time of one RHC decision (prediction + linearization + QP);
- nonlinear_vs_qp_time_ratio: eq. (20) solved by scipy's SLSQP on the nonlinear prediction (the same
  objective, bounds and sampled torque/contact constraints; gradients from the prediction's sensitivities,
  and a variant with scipy's own finite differences, both from P = 0, and a third started from the P the
  RHC's decision starts from) on the decision states of the walk, stopped as soon as it is as accurate as
  the RHC's decision, over the RHC decision time; with the accuracy of both;
- model calls: Pinocchio (lcw.model.Walker) against the closed-form model (lcw.closed_form), us per call;
- prediction: one torso prediction psi+ with sensitivities (eqs. 18-19, lcw.prediction) over a whole step,
  on the compiled backend (lcw.compiled) against the Pinocchio reference implementation, us per call;
- profile: cProfile of a 3-step RHC walk, the own time by component. Boost.Python functions (Pinocchio,
  ProxSuite) are invisible to cProfile: their time is in the own time of the lcw function calling them
  (the model-call table gives their cost per call).
The process pins itself to core 0 (like ``taskset -c 0``) unless --no-pin. No result is asserted.
"""

from __future__ import annotations

import argparse
import cProfile
import json
import math
import pstats
import sys
import time
import timeit
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import controller_spec, git_revision, machine_info, pin_to_one_core  # noqa: E402

from lcw.cli import number, positive_int  # noqa: E402
from lcw.closed_form import ClosedFormWalker  # noqa: E402
from lcw.hybrid import SimulationOptions, simulate  # noqa: E402
from lcw.impact import constrained_impact  # noqa: E402
from lcw.model import load_walker  # noqa: E402
from lcw.poincare import from_section  # noqa: E402
from lcw.profiles import BASES  # noqa: E402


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
    from lcw.prediction import Predictor, PredictorSettings
    from lcw.reference import ReferenceFamily

    gait = design_gait(walker)
    p = np.array([0.02, -0.03, 0.2, -0.1])
    a0 = np.array([1.0, -2.0])
    ref = ReferenceFamily().build(
        0.0, gait.step_time, gait.q_plus[:2], gait.dq_plus[:2], a0, gait.z2_final, gait.dz2_final, p
    )
    torso = np.array([gait.q_plus[2] + 0.01, gait.dq_plus[2] - 0.05])
    rows = []
    for backend, calls in (("compiled", 200), ("pinocchio", 10)):
        pr = Predictor(walker, PredictorSettings(max_step=0.01, backend=backend))
        pr.predict(ref, torso)  # compile / warm up
        t = min(timeit.repeat(lambda pr=pr: pr.predict(ref, torso), repeat=repeat, number=calls)) / calls
        rows.append({"backend": backend, "rk4_steps": pr.steps_for(ref.eta)[0], "us_per_call": 1e6 * t})
    return rows


# ---------------------------------------------------------------------- RHC decision capture
class CapturingController:
    """Wraps the RHC and records the inputs of every decision (for the nonlinear re-solve)."""

    def __init__(self, inner) -> None:
        self.inner = inner
        self.states: list[dict] = []
        self._t_k = 0.0

    def _start_guess(self, t, q, dq, a0, first: bool) -> np.ndarray:
        """The P the RHC's decision starts from (the plan in force in the new family, lcw.rhc)."""
        ctrl = self.inner
        eta = self._t_k + ctrl.t_f - t
        if eta <= 1e-9:
            return np.zeros(ctrl.horizon.dimension)
        base = ctrl.family.build(t, eta, q[:2], dq[:2], a0, ctrl.gait.z2_final, ctrl.gait.dz2_final)
        return ctrl._warm_start(base, first)

    def start_step(self, t, q, dq) -> None:  # noqa: D102
        self._t_k = t
        P0 = self._start_guess(t, q, dq, None, True)
        self.states.append(
            {"t": t, "t_k": t, "q": q.copy(), "dq": dq.copy(), "first": True, "a0": None, "P0": P0}
        )
        self.inner.start_step(t, q, dq)

    def next_update(self, t):  # noqa: D102
        return self.inner.next_update(t)

    def update(self, t, q, dq) -> None:  # noqa: D102
        ref = self.inner.reference
        a0 = None if ref is None else np.asarray(ref.evaluate(t)[2], dtype=float).copy()
        if self._t_k + self.inner.t_f - t <= 1e-9:  # past the planned impact the RHC decides nothing
            self.inner.update(t, q, dq)
            return
        P0 = self._start_guess(t, q, dq, a0, False)
        self.states.append(
            {"t": t, "t_k": self._t_k, "q": q.copy(), "dq": dq.copy(), "first": False, "a0": a0, "P0": P0}
        )
        self.inner.update(t, q, dq)

    def torque(self, t, q, dq):  # noqa: D102
        return self.inner.torque(t, q, dq)

    def compiled_law(self, t):  # noqa: D102 - the walk takes the simulator's compiled path like the RHC itself
        return self.inner.compiled_law(t)


def nonlinear_decision(
    ctrl, state: dict, target_error: float, use_gradient: bool, warm: bool = False
) -> dict:
    """Solve eq. (20) at one decision state with SLSQP on the nonlinear (horizon) prediction of the RHC:
    the same objective (weighted torso error after the horizon's last impact, plus the RHC's regularization;
    not the RHC's torque-change penalty, which only makes the RHC's problem harder), bounds on P and sampled
    torque and contact constraints; started from P = 0, or (``warm``) from the P the RHC's decision started
    from (the plan in force)."""
    from scipy.optimize import minimize

    s = ctrl.settings
    gait = ctrl.gait
    t, q, dq = state["t"], state["q"], state["dq"]
    eta = state["t_k"] + ctrl.t_f - t
    base = ctrl.family.build(t, eta, q[:2], dq[:2], state["a0"], gait.z2_final, gait.dz2_final)
    torso = np.array([q[2], dq[2]])
    w = np.asarray(s.weights, dtype=float)
    n = ctrl.horizon.dimension
    reg = np.asarray(getattr(ctrl, "_reg", np.full(n, s.regularization)), dtype=float)
    bound = np.broadcast_to(np.asarray(getattr(ctrl, "_bound", s.p_bound), dtype=float), (n,))
    bounds = [(-b, b) for b in bound]
    cache: dict = {}

    def pred(P):
        key = P.tobytes()
        if key not in cache:
            cache.clear()
            cache[key] = ctrl.horizon.predict(base, P, torso, state["first"])
        return cache[key]

    def err(pr) -> float:
        if pr.fell:
            return math.inf
        e = pr.torso_plus[-1] - ctrl.target
        return float(np.sqrt(np.sum(w * e**2) / np.sum(w)))

    def fun(P):
        pr = pred(P)
        if pr.fell:
            return 1e6
        e = pr.torso_plus[-1] - ctrl.target
        return float(np.sum(w * e**2) / np.sum(w) + reg @ (P * P))

    def jac(P):
        pr = pred(P)
        e = pr.torso_plus[-1] - ctrl.target
        return 2.0 * (w * e) @ pr.jacobians[-1][:, :n] / np.sum(w) + 2.0 * reg * P

    def cons(P):
        pr = pred(P)
        u, F = pr.sample_u, pr.sample_force
        if pr.fell or not u.size:
            return -np.ones(7)
        return np.concatenate(
            [
                s.u_max - u[:, 0],
                s.u_max + u[:, 0],
                s.u_max - u[:, 1],
                s.u_max + u[:, 1],
                F[:, 1],
                s.mu * F[:, 1] - F[:, 0],
                s.mu * F[:, 1] + F[:, 0],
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
                s.mu * dF[:, 1] - dF[:, 0],
                s.mu * dF[:, 1] + dF[:, 0],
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
    P0 = np.array(state["P0"], dtype=float) if warm else np.zeros(n)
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


def rhc_walk(
    walker, spec, steps: int, offset: float, rate: float
) -> tuple[dict, object, CapturingController]:
    ctrl = CapturingController(spec.builder(walker))
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    t0 = time.perf_counter()
    res = simulate(walker, ctrl, q, dq, steps)
    wall = time.perf_counter() - t0
    dec = np.array([d.wall_time for d in ctrl.inner.decisions])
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
    )


def hzd_walk(walker, steps: int, integrator: str = "auto") -> dict:
    """An N-step HZD walk from the orbit guess; ``integrator`` "auto" takes the compiled path
    (:class:`lcw.fast_hybrid.HZDLaw`), "scipy" the SciPy path. A 1-step walk first loads the Numba cache."""
    spec = controller_spec("hzd", walker)
    q, dq = from_section(spec.z_guess)
    opts = SimulationOptions(integrator=integrator)
    simulate(walker, spec.builder(walker), q, dq, 1, opts)
    t0 = time.perf_counter()
    res = simulate(walker, spec.builder(walker), q, dq, steps, opts)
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
    ("prediction (RK4 + sensitivities)", ("lcw/prediction.py", "lcw/compiled.py")),
    ("reference family", ("lcw/reference.py",)),
    ("QP (ProxSuite + rows)", ("lcw/qp.py", "proxsuite")),
    ("RHC decision logic", ("lcw/rhc.py", "lcw/gait.py")),
    ("tracking (IO linearization)", ("lcw/tracking.py",)),
    ("stance dynamics / model", ("lcw/stance_dynamics.py", "lcw/model.py", "lcw/impact.py")),
    ("simulator (SciPy or compiled integrator)", ("lcw/hybrid.py", "lcw/fast_hybrid.py", "scipy/integrate")),
    ("NumPy", ("numpy",)),
)


def profile_rhc(walker, spec, steps: int, offset: float, rate: float) -> dict:
    q, dq = from_section(spec.z_guess + np.array([0.0, offset, 0.0, 0.0, rate]))
    ctrl = spec.builder(walker)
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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--json", type=Path)
    ap.add_argument("--steps", type=positive_int, default=30)
    ap.add_argument("--decisions", type=positive_int, default=10, help="RHC N_c (default 10)")
    ap.add_argument("--controller", choices=tuple(BASES), default="rhc", help="RHC variant (default rhc)")
    ap.add_argument(
        "--nonlinear-states", type=positive_int, default=20, help="decision states re-solved by SLSQP"
    )
    ap.add_argument("--profile-steps", type=positive_int, default=3)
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
    args = ap.parse_args(argv)
    pinned = False if args.no_pin else pin_to_one_core(0)
    machine = machine_info()
    print(
        f"machine: {machine['cpu']}, {machine['logical_cpus']} logical CPUs, "
        f"{'pinned to core 0' if pinned else 'not pinned'}; Python {machine['python']}, "
        f"Pinocchio {machine['pinocchio']}, ProxSuite {machine['proxsuite']}, SciPy {machine['scipy']}; "
        f"lcw {git_revision()}",
        flush=True,
    )
    walker = load_walker()
    report: dict = {"machine": machine, "pinned_core0": pinned, "revision": git_revision()}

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

    print(f"\nHZD walk, {args.steps} steps ...", flush=True)
    report["hzd_walk"] = hzd_walk(walker, args.steps)
    print(f"  {report['hzd_walk']}")
    report["hzd_walk_scipy"] = hzd_walk(walker, args.steps, "scipy")
    print(f"  {report['hzd_walk_scipy']}")

    spec = controller_spec(args.controller, walker, decisions=args.decisions)
    report["controller"] = {"name": spec.name, "label": spec.label}
    print(
        f"\n{spec.label} walk, {args.steps} steps, N_c = {args.decisions}, from the orbit with the torso off by "
        f"({args.torso_offset} rad, {args.torso_rate} rad/s) ...",
        flush=True,
    )
    walk, _res, cap = rhc_walk(walker, spec, args.steps, args.torso_offset, args.torso_rate)
    report["rhc_walk"] = walk
    print(f"  {walk}")

    print(f"\nnonlinear (SLSQP) vs QP on {args.nonlinear_states} decision states ...", flush=True)
    ctrl = cap.inner
    decisions = ctrl.decisions
    idx = np.linspace(0, min(len(decisions), len(cap.states)) - 1, args.nonlinear_states).round().astype(int)
    rows = []
    for i in idx:
        d = decisions[i]
        st = cap.states[i]
        assert abs(st["t"] - d.t) < 1e-12, "decision records and captured states are out of step"
        target = max(d.predicted_error, 1e-12) * (1 + 1e-9)
        row = {
            "decision": int(i),
            "first": st["first"],
            "rhc_time_s": d.wall_time,
            "rhc_error": d.predicted_error,
        }
        for key, grad, warm in (
            ("slsqp_grad", True, False),
            ("slsqp_fd", False, False),
            ("slsqp_warm", True, True),
        ):
            r = nonlinear_decision(ctrl, st, target, grad, warm)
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

    summary = {
        "realtime_factor": walk["realtime_factor"],
        "decision_time_median_s": walk["decision_time_median_s"],
        "decision_time_p95_s": walk["decision_time_p95_s"],
        "nonlinear_vs_qp_time_ratio": report["nonlinear_vs_qp_time_ratio"],
        "hzd_realtime_factor": report["hzd_walk"]["realtime_factor"],
        "hzd_realtime_factor_scipy": report["hzd_walk_scipy"]["realtime_factor"],
    }
    report.update(summary)
    print("\n| metric | value | goal |\n|---|---|---|")
    print(
        f"| realtime factor, {spec.name} (N_c = {args.decisions}), {args.steps} steps | {walk['realtime_factor']:.2f} | >= 50 |"
    )
    print(f"| decision time median | {1e3 * walk['decision_time_median_s']:.2f} ms | <= 1 ms |")
    print(f"| decision time p95 | {1e3 * walk['decision_time_p95_s']:.2f} ms | |")
    print(f"| nonlinear (SLSQP) / QP time | {report['nonlinear_vs_qp_time_ratio']:.1f} | >= 10 |")
    print(f"| realtime factor, HZD | {report['hzd_walk']['realtime_factor']:.2f} | |")
    print(
        f"| realtime factor, HZD, SciPy path (integrator scipy) | {report['hzd_walk_scipy']['realtime_factor']:.2f} | |"
    )
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(report, indent=1, default=float))
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
