"""Gait design (lcw.gait): the fixed point is a periodic orbit of the full simulation, and it is physical."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw import simulate
from lcw.errors import GaitError
from lcw.gait import GaitParameters, base_reference_controller, design_gait, simulate_cycle
from lcw.model import PhysicalLimits


def test_designed_orbit_is_periodic_in_the_full_simulation(walker, default_gait):
    g = default_gait
    # S2^f on the guard with the swing foot ahead and coming down
    assert g.z2_final[0] + g.z2_final[1] == pytest.approx(0.0, abs=1e-15)
    assert g.z2_final[0] > g.z2_final[1]
    assert g.dz2_final[0] + g.dz2_final[1] > 0
    # the post-impact state is the impact map of the pre-impact state (eqs. 7-10)
    imp = walker.impact(g.q_minus, g.dq_minus)
    np.testing.assert_allclose(imp.q_plus, g.q_plus, atol=1e-14)
    np.testing.assert_allclose(imp.dq_plus, g.dq_plus, atol=1e-12)
    # three steps of the simulator (DOP853, contact checks) come back to the same post-impact state
    res = simulate_cycle(walker, g, steps=3)
    assert res.ok, res.message
    for step in res.steps:
        assert step.duration == pytest.approx(g.step_time, abs=1e-6)
        np.testing.assert_allclose(step.q_post, g.q_plus, atol=1e-7)
    # the uncontrolled orbit is unstable (torso = inverted pendulum): errors grow from step to step,
    # but over three steps they stay small when the start is exact
    np.testing.assert_allclose(res.steps[-1].dq_post, g.dq_plus, atol=1e-5)
    assert g.cycle_error < 1e-7


def test_designed_orbit_is_physical(default_gait):
    g = default_gait
    p = g.params
    assert g.min_normal_force > 0
    assert g.max_friction_ratio <= p.limits.mu
    assert g.impulse[1] > 0 and g.impulse_friction_ratio <= p.limits.mu
    assert g.trailing_foot_speed > 0
    assert g.peak_torque <= p.limits.u_max
    assert 0.0 < g.torso_post[0] < math.pi / 2  # torso leaning forward
    assert "S1^f" in g.summary()


def test_uncontrolled_step_map_multiplies_errors(walker, default_gait):
    """The monodromy's unstable eigenvalue is what a simulated perturbation grows by (independent check)."""
    g = default_gait
    ev, vecs = np.linalg.eig(g.monodromy)
    k = int(np.argmax(np.abs(ev)))
    assert abs(ev[k]) > 2.0
    eps = 1e-6
    v = np.real(vecs[:, k])
    q = g.q_minus + np.array([0.0, 0.0, eps * v[0]])
    dq = g.dq_minus + np.array([0.0, 0.0, eps * v[1]])
    imp = walker.impact(q, dq)
    res = simulate(walker, base_reference_controller(walker, g), imp.q_plus, imp.dq_plus, 1)
    step = res.steps[0]
    growth = np.array([step.q_pre[2] - g.q_minus[2], step.dq_pre[2] - g.dq_minus[2]]) / eps
    np.testing.assert_allclose(growth, np.real(ev[k]) * v, rtol=2e-2, atol=2e-2)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"final_velocities": (1.0, -1.2)}, "move down"),
        ({"step_time": -0.5}, "step time"),
        ({"step_angle": 1.0}, "step angle"),
        ({"final_velocities": (math.nan, 0.0)}, "finite"),
    ],
)
def test_impossible_parameters_are_rejected(kwargs, match):
    with pytest.raises(GaitError, match=match):
        GaitParameters(**kwargs)


def test_gait_without_periodic_orbit_raises_with_numbers(walker):
    with pytest.raises(GaitError, match=r"no periodic orbit.*t_f = 0.6 s"):
        design_gait(walker, GaitParameters(step_time=0.6, final_velocities=(0.8, -0.64)), verify=False)


def test_orbit_beyond_the_torque_bound_is_rejected(walker):
    with pytest.raises(GaitError, match="peak torque"):
        design_gait(walker, GaitParameters(limits=PhysicalLimits(u_max=30.0)), verify=False)
