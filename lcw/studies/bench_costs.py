"""What one model call and one prediction cost (``scripts/bench.py``): Pinocchio (:class:`lcw.model.Walker`)
against the closed-form model (:mod:`lcw.model.closed_form`), and one torso prediction psi+ with its
sensitivities (eqs. 18-19) over a whole step on the compiled backend against the Pinocchio reference
implementation (:mod:`lcw.planning.prediction`). Wall times, best of a few repeats; they are measurements,
never checked."""

from __future__ import annotations

import functools
import timeit

import numpy as np

from lcw.model import constrained_impact
from lcw.model.closed_form import ClosedFormWalker
from lcw.model.walker import Walker


def model_call_costs(walker: Walker, repeat: int = 3, number: int = 2000) -> list[dict]:
    """Per call (us), Pinocchio and the closed form at one random state: M(q), N + G, the forward dynamics,
    M_e(q), J_2(q) and the impact (eq. 7), best of ``repeat`` x ``number`` calls."""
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


def prediction_costs(walker: Walker, repeat: int = 5) -> list[dict]:
    """One prediction over a whole step (the first decision of a step, n_p = 4 sensitivities), per backend
    (compiled first, then Pinocchio): its RK4 steps and us per call, best of ``repeat``."""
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
        t = min(timeit.repeat(functools.partial(pr.predict, ref, torso), repeat=repeat, number=calls)) / calls
        rows.append({"backend": backend, "rk4_steps": pr.steps_for(ref.eta)[0], "us_per_call": 1e6 * t})
    return rows


def compiled_prediction_s(rows: list[dict]) -> float:
    """The wall time of one compiled prediction (s) from the rows of :func:`prediction_costs`."""
    return next(r["us_per_call"] for r in rows if r["backend"] == "compiled") * 1e-6


def cost_lines(calls: list[dict], predictions: list[dict]) -> list[str]:
    """The two tables, as printed."""
    lines = ["| call | Pinocchio (us) | closed form (us) | ratio |", "|---|---|---|---|"]
    lines += [
        f"| {r['call']} | {r['pinocchio_us']:.1f} | {r['closed_form_us']:.1f} | {r['ratio']:.2f} |"
        for r in calls
    ]
    lines += [
        "",
        "one prediction psi+ with 4 sensitivities over a 0.8 s step:",
        "| backend | RK4 steps | us per call |",
        "|---|---|---|",
    ]
    lines += [f"| {r['backend']} | {r['rk4_steps']} | {r['us_per_call']:.0f} |" for r in predictions]
    by = {r["backend"]: r["us_per_call"] for r in predictions}
    lines.append(f"  compiled / Pinocchio: {by['pinocchio'] / by['compiled']:.0f}x faster")
    return lines
