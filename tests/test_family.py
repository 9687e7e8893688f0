"""The gait family (lcw.gait.family, built by lcw.gait.continuation): its members are periodic orbits of the
full simulator, within the margins, continuous in speed, with the cost of transport of their energy balance.
The members checked here are those of a short segment (0.9 and 1.0 m/s, the ``speed_family`` fixture);
docs/concepts/gait.md checks the whole family (0.40-1.35 m/s) the same way."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw.errors import GaitError
from lcw.gait import (
    PLANNING_MARGINS,
    FamilySettings,
    GaitParameters,
    cost_of_transport,
    physical_problems,
    simulate_cycle,
)
from lcw.gait.continuation import select
from lcw.rhc import ContactRows, GuardRows, TorqueRows


def test_every_member_is_a_fixed_point_of_the_full_simulator(walker, speed_family):
    """One step of the full simulator (DOP853 on the Pinocchio model, legs tracking the p = 0 reference) from
    the member's post-impact state ends at that state again, to 1e-6 (the orbit is found on the RK4
    prediction, an independent integration)."""
    family, _, _ = speed_family
    assert [m.speed for m in family.members] == pytest.approx([0.9, 1.0])
    for m in family.members:
        res = simulate_cycle(walker, m.gait)
        assert res.ok, res.message
        step = res.steps[0]
        err = np.max(np.abs(np.concatenate([step.q_post - m.gait.q_plus, step.dq_post - m.gait.dq_plus])))
        assert err < 1e-6
        assert step.step_length / step.duration == pytest.approx(m.speed, rel=1e-6)


def test_members_keep_the_planning_margins(walker, speed_family):
    family, settings, _ = speed_family
    limits = settings.limits
    for m in family.members:
        assert physical_problems(m.gait, PLANNING_MARGINS) == []
        res = simulate_cycle(walker, m.gait)
        step = res.steps[0]
        assert np.max(step.max_abs_torque) <= limits.u_max - PLANNING_MARGINS.torque
        assert step.max_friction_ratio <= limits.mu - PLANNING_MARGINS.friction
        assert step.impulse_friction_ratio <= limits.mu - PLANNING_MARGINS.friction
        assert step.min_normal_force >= PLANNING_MARGINS.normal_force
        assert step.trailing_foot_velocity[1] >= PLANNING_MARGINS.lift_off
        assert m.correction_torque <= settings.max_correction_torque * (1 + 1e-6)


def test_the_default_margins_are_the_rhc_planning_margins():
    contact = ContactRows()
    assert (PLANNING_MARGINS.torque, PLANNING_MARGINS.friction) == (
        TorqueRows().margin,
        contact.friction_margin,
    )
    assert (PLANNING_MARGINS.normal_force, PLANNING_MARGINS.approach_rate) == (
        contact.min_normal_force,
        GuardRows().min_approach_rate,
    )


def test_net_hip_work_is_the_energy_lost_at_impact(walker, closed_form, speed_family):
    """On a periodic orbit on level ground the hips' net work over a step is the kinetic energy the impact
    takes: checked on the simulated step (its torques and rates) against the closed-form mass matrix. The
    cost of transport counts the positive part of the same power; on the prediction and on the simulated step
    they agree."""
    family, _, _ = speed_family
    for m in family.members:
        g, c = m.gait, simulate_cycle(walker, m.gait).trajectory
        power = np.sum(c.u * (c.dq[:, :2] - c.dq[:, 2:3]), axis=1)
        net = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(c.t)))
        ke = lambda q, dq: 0.5 * dq @ closed_form.mass_matrix(q) @ dq  # noqa: E731
        lost = ke(g.q_minus, g.dq_minus) - ke(g.q_plus, g.dq_plus)
        assert net == pytest.approx(lost, rel=2e-3)
        assert m.simulated_cost_of_transport == pytest.approx(m.cost_of_transport, rel=2e-2)
        assert m.cost_of_transport * walker.params.total_mass * walker.params.g * m.step_length >= net


def test_cost_of_transport_counts_positive_work_only():
    t = np.linspace(0.0, 2.0, 201)
    dq = np.column_stack([np.full_like(t, 1.0), np.full_like(t, -1.0), np.zeros_like(t)])
    u = np.column_stack([np.full_like(t, 3.0), np.full_like(t, 5.0)])  # hip 1: +3 W, hip 2: -5 W
    assert cost_of_transport(t, dq, u, weight=2.0, distance=1.5) == pytest.approx(3.0 * 2.0 / (2.0 * 1.5))


def test_family_is_continuous_in_speed(walker, speed_family):
    """The criterion's own optimum halfway between two members lies near the mean of theirs: a smooth family
    puts it off the mean by the curvature only, ~x'' dv^2 / 8, while a jump between branches of the optimum
    would put it at one of them, half the members' difference off. Checked: less than a quarter of it."""
    family, settings, _ = speed_family
    a, b = family.members
    v = 0.5 * (a.speed + b.speed)
    mid = select(walker, settings, v, 0.5 * (a.x + b.x), 0.5 * (a.torso_minus + b.torso_minus))
    x_mid = np.array([mid.params.step_angle, *mid.params.final_velocities])
    for mine, left, right in ((x_mid, a.x, b.x), (mid.torso_post, a.gait.torso_post, b.gait.torso_post)):
        assert np.all(np.abs(mine - 0.5 * (left + right)) <= 0.25 * np.abs(right - left) + 1e-9)
    between = family.gait(v, walker)  # the interpolated orbit the RHC walks there
    assert np.max(np.abs(between.torso_post - mid.torso_post)) < 0.25 * np.max(
        np.abs(b.gait.torso_post - a.gait.torso_post)
    )
    assert between.params.step_time * v == pytest.approx(
        2 * walker.params.r * math.sin(between.params.step_angle)
    )


@pytest.mark.parametrize("speed", [2.0, 0.5, -1.0, math.nan])
def test_a_speed_outside_the_family_names_the_reachable_range(walker, speed_family, speed):
    family, _, _ = speed_family
    with pytest.raises(GaitError, match=r"outside the gait family: it reaches 0\.900-1\.000 m/s"):
        family.gait(speed, walker)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"speed_range": (1.0, 0.5)}, "speed_range"),
        ({"speed_step": 0.0}, "speed_step"),
        ({"step_angle_range": (0.1, 1.0)}, "step_angle_range"),
        ({"max_correction_torque": -1.0}, "max_correction_torque"),
        ({"correction_error": (0.03, math.inf)}, "correction_error"),
    ],
)
def test_settings_are_range_checked(kwargs, field):
    with pytest.raises(GaitError, match=field):
        FamilySettings(**kwargs)


def test_a_family_that_cannot_be_started_says_why(walker):
    """No orbit within 2 N m of correction torque: the continuation cannot start, and the error says where."""
    settings = FamilySettings(max_correction_torque=2.0, start=GaitParameters(0.4011, 0.822, (1.965, 1.49)))
    with pytest.raises(GaitError, match=r"cannot be started at the default orbit \(0\.950 m/s\).*correct"):
        from lcw.gait import build_family

        build_family(walker, settings)
