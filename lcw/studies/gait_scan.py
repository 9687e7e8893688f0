"""The gait scan: a grid over the designer's gait parameters (step angle alpha, step time t_f, leg velocities
at the step's end), one :func:`lcw.gait.design_gait` per case, on :mod:`lcw.sweeps.campaign`
(``scripts/gait_scan.py``).

A :class:`GaitCase` records whether the periodic orbit of those targets exists and is physical
("feasible"; else "infeasible" and the designer's reason), and for a feasible one its speed, peak torque,
contact margins, the post-impact torso state S1^f and the moduli of the uncontrolled step map's eigenvalues
(the Jacobian of the designer's Newton iteration, so they cost nothing more): the larger, about 7 for the
default gait, says how unstable the torso is without the RHC.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from lcw.controllers import shared_walker
from lcw.errors import GaitError
from lcw.gait import GaitParameters, design_gait
from lcw.sweeps import CaseFields, grid


@dataclass(frozen=True)
class GaitCase(CaseFields):
    """One gait of the scan (module doc): step angle (rad), step time (s), end leg velocities (rad/s)."""

    kind: ClassVar[str] = "gait"
    step_angle: float
    step_time: float
    dq1f: float
    dq2f: float

    def __post_init__(self) -> None:
        for name in ("step_angle", "step_time", "dq1f", "dq2f"):
            object.__setattr__(self, name, float(getattr(self, name)))

    def prepare(self) -> None:
        _warm()

    def run(self) -> dict:
        try:
            params = GaitParameters(self.step_angle, self.step_time, (self.dq1f, self.dq2f))
            g = design_gait(shared_walker(), params)
        except GaitError as exc:
            return {"status": "infeasible", "reason": str(exc)}
        moduli = sorted(np.abs(np.linalg.eigvals(g.monodromy)).tolist())
        return {
            "status": "feasible",
            "reason": None,
            "speed_m_per_s": g.speed,
            "step_length_m": g.step_length,
            "peak_torque_Nm": g.peak_torque,
            "min_normal_force_N": g.min_normal_force,
            "max_friction_ratio": g.max_friction_ratio,
            "impulse_friction_ratio": g.impulse_friction_ratio,
            "trailing_foot_speed_m_per_s": g.trailing_foot_speed,
            "torso_post_rad": float(g.torso_post[0]),
            "torso_post_rate_rad_per_s": float(g.torso_post[1]),
            "unstable_multiplier": moduli[-1],
            "stable_multiplier": moduli[0],
            "fixed_point_residual": g.fixed_point_residual,
            "cycle_error": g.cycle_error,
        }


@functools.cache
def _warm() -> None:
    """Design the default gait once per process: the designer's compiled kernels are then loaded."""
    design_gait(shared_walker())


def gait_cases(
    step_angles: Sequence[float], step_times: Sequence[float], dq1f: Sequence[float], dq2f: Sequence[float]
) -> list[GaitCase]:
    """Every combination, the last axis fastest."""
    points = grid(step_angle=step_angles, step_time=step_times, dq1f=dq1f, dq2f=dq2f)
    return [GaitCase(**p) for p in points]


def table_lines(rows: Sequence[dict]) -> list[str]:
    """A Markdown table of the scan's rows."""
    out = [
        "| alpha (rad) | t_f (s) | dq1f, dq2f (rad/s) | status | speed (m/s) | peak |u| (N m) | min F_n (N) "
        "| S1^f (rad, rad/s) | unstable multiplier | why not |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        head = (
            f"| {r['step_angle']:.4f} | {r['step_time']:.3f} | {r['dq1f']:.3f}, {r['dq2f']:.3f} "
            f"| {r['status']} |"
        )
        if r["status"] == "feasible":
            out.append(
                f"{head} {r['speed_m_per_s']:.3f} | {r['peak_torque_Nm']:.1f} | "
                f"{r['min_normal_force_N']:.1f} | {r['torso_post_rad']:.4f}, "
                f"{r['torso_post_rate_rad_per_s']:.4f} | {r['unstable_multiplier']:.3g} | |"
            )
        else:
            why = (r.get("reason") or r.get("fault") or "").replace("|", "\\|")
            out.append(f"{head} | | | | | {why} |")
    return out
