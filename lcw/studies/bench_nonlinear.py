"""The RHC's decisions against SLSQP on the same problems (``scripts/bench.py``): eq. (20) of each captured
decision solved again by :func:`lcw.rhc.nonlinear.solve_nonlinear` on the nonlinear prediction, with the
prediction's sensitivities and with SciPy's finite differences (both from P = 0), and with the
sensitivities from the P the RHC's decision started from; each stopped as soon as it is as accurate as the
RHC's decision (its predicted torso error), and timed against the RHC's decision time."""

from __future__ import annotations

import numpy as np

from lcw.errors import ControllerError
from lcw.rhc.nonlinear import merit_of, solve_nonlinear

VARIANTS = (
    ("slsqp_grad", "SLSQP, sensitivities", True, False),
    ("slsqp_fd", "SLSQP, finite differences", False, False),
    ("slsqp_warm", "SLSQP, sensitivities, from the RHC's start", True, True),
)
"""(key, label, gradient from the sensitivities, started from the RHC's start rather than P = 0)."""


def nonlinear_vs_qp(decisions: list, captured: list[tuple], states: int) -> dict:
    """SLSQP against the RHC on ``states`` decisions spread over the walk (``decisions``: the controller's
    :class:`lcw.rhc.DecisionRecord` list; ``captured``: the (problem, start P) of each, from its
    ``on_decision`` hook): a row per decision (the RHC's time, error and merit; per variant of
    :data:`VARIANTS` its time, error, merit, whether it reached the RHC's error, its iterations and status),
    and per variant the median time, the ratio of the medians over the RHC's, the median of the ratios, the
    count that reached the RHC's accuracy and the median error."""
    count = min(len(decisions), len(captured))
    if count == 0:
        raise ControllerError("no decisions to solve again: the walk made none")
    idx = np.unique(np.linspace(0, count - 1, states).round().astype(int))
    rows = []
    for i in idx:
        d = decisions[i]
        problem, P0 = captured[i]
        if abs(problem.base.t0 - d.t) >= 1e-12:
            raise ControllerError(f"decision {i}: the records and the captured problems are out of step")
        stop = max(d.predicted_error, 1e-12) * (1 + 1e-9)
        row = {
            "decision": int(i),
            "first": problem.first,
            "rhc_time_s": d.wall_time,
            "rhc_error": d.predicted_error,
            "rhc_merit": merit_of(problem, problem.predict(d.p), d.p),
        }
        for key, _label, gradient, warm in VARIANTS:
            start = P0 if warm else np.zeros_like(P0)
            r = solve_nonlinear(problem, start, stop_error=stop, gradient=gradient)
            row.update(
                {
                    f"{key}_time_s": r.wall_time,
                    f"{key}_error": r.error,
                    f"{key}_merit": r.merit,
                    f"{key}_reached": r.reached,
                    f"{key}_iterations": r.iterations,
                    f"{key}_evaluations": r.evaluations,
                    f"{key}_status": r.status,
                }
            )
        rows.append(row)
    rhc_t = np.array([r["rhc_time_s"] for r in rows])
    out: dict = {
        "states": rows,
        "rhc_time_median_s": float(np.median(rhc_t)),
        "rhc_error_median": float(np.median([r["rhc_error"] for r in rows])),
    }
    for key, _label, _gradient, _warm in VARIANTS:
        t = np.array([r[f"{key}_time_s"] for r in rows])
        out[key] = {
            "time_median_s": float(np.median(t)),
            "ratio_of_medians": float(np.median(t) / np.median(rhc_t)),
            "ratio_median": float(np.median(t / rhc_t)),
            "reached_rhc_accuracy": int(sum(r[f"{key}_reached"] for r in rows)),
            "error_median": float(np.median([r[f"{key}_error"] for r in rows])),
        }
    return out


def nonlinear_lines(result: dict) -> list[str]:
    """The comparison, as printed."""
    n = len(result["states"])
    lines = [
        f"  RHC decision median {1e3 * result['rhc_time_median_s']:.2f} ms, predicted error median "
        f"{result['rhc_error_median']:.2e}"
    ]
    for key, label, _gradient, _warm in VARIANTS:
        v = result[key]
        lines.append(
            f"  {label}: median {1e3 * v['time_median_s']:.2f} ms, ratio {v['ratio_of_medians']:.1f}, "
            f"reached the RHC's accuracy on {v['reached_rhc_accuracy']}/{n}, "
            f"error median {v['error_median']:.2e}"
        )
    return lines
