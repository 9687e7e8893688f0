"""lcw.studies.gait_scan: a feasible gait's row holds the designed orbit (its speed is 2 sin(alpha) / t_f
for the unit legs, its uncontrolled torso is unstable); an impossible one says why."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw.studies.gait_scan import gait_cases, table_lines
from lcw.sweeps import Sweep, SweepOptions


def test_gait_scan_rows(default_gait):
    p = default_gait.params
    cases = gait_cases([p.step_angle], [p.step_time], [p.final_velocities[0]], [p.final_velocities[1], -2.0])
    with Sweep(SweepOptions(progress=False)) as sweep:
        feasible, impossible = sweep.run(cases)
    assert feasible["status"] == "feasible" and feasible["reason"] is None
    assert feasible["speed_m_per_s"] == pytest.approx(2 * math.sin(p.step_angle) / p.step_time, rel=1e-12)
    moduli = sorted(np.abs(np.linalg.eigvals(default_gait.monodromy)))
    assert feasible["unstable_multiplier"] == pytest.approx(moduli[1], rel=1e-9) and moduli[1] > 1.0
    assert feasible["stable_multiplier"] == pytest.approx(moduli[0], rel=1e-9)
    assert (feasible["torso_post_rad"], feasible["torso_post_rate_rad_per_s"]) == pytest.approx(
        tuple(default_gait.torso_post), abs=1e-12
    )
    assert feasible["peak_torque_Nm"] <= p.limits.u_max and feasible["min_normal_force_N"] > 0
    assert impossible["status"] == "infeasible" and "swing foot must move down" in impossible["reason"]
    lines = table_lines([feasible, impossible])
    assert len(lines) == 4 and "| feasible |" in lines[2] and "swing foot must move down" in lines[3]
