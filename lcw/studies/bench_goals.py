"""The speed goals of ``scripts/bench.py``: the summary of a run and four ratios of its measurements, each
measured in the same run, with the goal and the aim of each. They are measurements: nothing fails on a goal.

- ``realtime_factor / realtime_limit``: the RHC walk's realtime factor over the one its decisions allow,
  ``realtime_limit = 1 / (1 / hzd_realtime_factor + decisions_per_simulated_second x
  decision_time_median_s)``:
  simulating costs what the HZD walk's simulation costs per simulated second, plus the decisions, each at the
  median decision time. Goal >= 0.8, aim 0.95.
- ``decision_time_median_s / compiled_prediction_s``: a decision over one compiled torso prediction with
  sensitivities over a step, what a decision cannot do without. Goal <= 2, aim 1.5.
- ``mujoco_realtime_factor / mujoco_bare_realtime_factor``: the controller on MuJoCo at a 1 kHz control rate
  over bare ``mujoco.mj_step`` calls at the same time step. Goal >= 0.3, aim 0.6.
- ``mujoco_loop_realtime_factor / mujoco_bare_realtime_factor``: the same with the controller's decisions'
  wall time taken out: the engine's own loop over bare steps (the decisions of a walk on MuJoCo, off the
  controller's rigid model, cost more than the loop, which the ratio above includes). Goal >= 0.3, aim 0.6.
"""

from __future__ import annotations

import math

RATIOS = (
    (
        "realtime factor / limit of its decisions",
        "realtime_over_limit",
        (">=", 0.8, 0.95),
    ),
    ("decision time median / compiled prediction", "decision_over_prediction", ("<=", 2.0, 1.5)),
    ("MuJoCo realtime factor / bare mj_step", "mujoco_over_bare", (">=", 0.3, 0.6)),
    ("MuJoCo realtime factor, decisions taken out / bare mj_step", "mujoco_loop_over_bare", (">=", 0.3, 0.6)),
)
"""(label, key, (direction, goal, aim)) of each ratio."""


def realtime_limit(summary: dict) -> float:
    """``1 / (1 / hzd_realtime_factor + decisions_per_simulated_second x decision_time_median_s)``
    (module doc)."""
    return 1.0 / (
        1.0 / summary["hzd_realtime_factor"]
        + summary["decisions_per_simulated_second"] * summary["decision_time_median_s"]
    )


def goal_ratios(summary: dict) -> list[dict]:
    """The ratios of the module doc that the summary's measurements give (those of a run without an RHC walk
    or without MuJoCo are left out): label, key, value, direction (">=" or "<="), goal, aim, and whether the
    value meets the goal and the aim."""
    have = summary.keys()
    values = {}
    if {
        "realtime_factor",
        "hzd_realtime_factor",
        "decisions_per_simulated_second",
        "decision_time_median_s",
    } <= have:
        values["realtime_over_limit"] = summary["realtime_factor"] / realtime_limit(summary)
    if {"decision_time_median_s", "compiled_prediction_s"} <= have:
        values["decision_over_prediction"] = (
            summary["decision_time_median_s"] / summary["compiled_prediction_s"]
        )
    if {"mujoco_realtime_factor", "mujoco_bare_realtime_factor"} <= have:
        values["mujoco_over_bare"] = (
            summary["mujoco_realtime_factor"] / summary["mujoco_bare_realtime_factor"]
        )
    if {"mujoco_loop_realtime_factor", "mujoco_bare_realtime_factor"} <= have:
        values["mujoco_loop_over_bare"] = (
            summary["mujoco_loop_realtime_factor"] / summary["mujoco_bare_realtime_factor"]
        )
    out = []
    for label, key, (direction, goal, aim) in RATIOS:
        if key not in values:
            continue
        v = values[key]
        meets = (lambda x, v=v: v >= x) if direction == ">=" else (lambda x, v=v: v <= x)
        out.append(
            {
                "label": label,
                "key": key,
                "value": v,
                "direction": direction,
                "goal": goal,
                "aim": aim,
                "meets_goal": bool(math.isfinite(v) and meets(goal)),
                "meets_aim": bool(math.isfinite(v) and meets(aim)),
            }
        )
    return out


def summary_lines(summary: dict, name: str, steps: int) -> list[str]:
    """The table of the run's main numbers (controller ``name``, ``steps`` steps), as printed."""
    s = summary
    rows = []
    if "realtime_factor" in s:
        rows += [
            f"| realtime factor, {name}, {steps} steps | {s['realtime_factor']:.2f} | >= 50 |",
            f"| decisions per simulated second | {s['decisions_per_simulated_second']:.1f} | |",
            f"| decision time median | {1e3 * s['decision_time_median_s']:.2f} ms | <= 1 ms |",
            f"| decision time p95 | {1e3 * s['decision_time_p95_s']:.2f} ms | |",
            f"| nonlinear (SLSQP) / QP time | {s['nonlinear_vs_qp_time_ratio']:.1f} | >= 10 |",
        ]
    if "compiled_prediction_s" in s:
        rows.append(f"| one compiled prediction over a step | {1e3 * s['compiled_prediction_s']:.3f} ms | |")
    if "decision_time_over_paper_rhc" in s:
        rows.append(
            f"| decision time median, {name} / rhc, same run "
            f"| {s['decision_time_over_paper_rhc']:.2f} | <= 2 |"
        )
    if "hzd_realtime_factor" in s:
        rows += [
            f"| realtime factor, HZD | {s['hzd_realtime_factor']:.2f} | |",
            "| realtime factor, HZD, SciPy path (integrator scipy) "
            f"| {s['hzd_realtime_factor_scipy']:.2f} | |",
        ]
    if "mujoco_realtime_factor" in s:
        rows += [
            f"| realtime factor, {name} on MuJoCo (1 kHz control) | {s['mujoco_realtime_factor']:.2f} | |",
            f"| realtime factor, bare mj_step (same time step) | {s['mujoco_bare_realtime_factor']:.0f} | |",
            f"| MuJoCo / rigid realtime factor, same run | {s['mujoco_vs_rigid_realtime_ratio']:.3f} | |",
        ]
    return ["| metric | value | goal |", "|---|---|---|", *rows]


def ratio_lines(ratios: list[dict]) -> list[str]:
    """The goal ratios (:func:`goal_ratios`), as printed."""
    lines = ["| ratio | value | goal | aim | meets |", "|---|---|---|---|---|"]
    for r in ratios:
        meets = "aim" if r["meets_aim"] else "goal" if r["meets_goal"] else "no"
        d = r["direction"]
        lines.append(f"| {r['label']} | {r['value']:.3f} | {d} {r['goal']:g} | {d} {r['aim']:g} | {meets} |")
    return lines
