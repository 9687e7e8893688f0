"""lcw.sim.simulator: guard, event timing, energy conservation, and failure statuses of the simulator."""

from __future__ import annotations

import numpy as np
import pytest

import lcw
from lcw.sim import FunctionController, SimulationOptions, guard, is_impact, simulate

ALPHA = np.pi / 8
T_STEP = 0.4  # s


class ComputedTorque:
    """Test oracle: makes z2 = (q1, q2) follow q1 = -a + 2a t/T, q2 = a - 2a t/T + c t (t - T) exactly.

    Then q1 + q2 = c t (t - T) vanishes at t = T, crossing upward, with q1 = a > q2 = -a: the impact time
    is known in closed form. u solves the three equations of eq. (1) for (u1, u2, ddq3).
    """

    def __init__(self, walker: lcw.Walker, c: float = 1.0) -> None:
        self.w, self.c = walker, c
        self.t0 = 0.0

    def ref(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, T, c = ALPHA, T_STEP, self.c
        z = np.array([-a + 2 * a * t / T, a - 2 * a * t / T + c * t * (t - T)])
        dz = np.array([2 * a / T, -2 * a / T + c * (2 * t - T)])
        ddz = np.array([0.0, 2 * c])
        return z, dz, ddz

    def start_step(self, t, q, dq):
        self.t0 = t

    def next_update(self, t):
        return None

    def update(self, t, q, dq):
        pass

    def torque(self, t, q, dq):
        z, dz, ddz = self.ref(t - self.t0)
        ddz_des = ddz + 40.0 * (dz - dq[:2]) + 400.0 * (z - q[:2])
        M, h, S = self.w.mass_matrix(q), self.w.bias(q, dq), self.w.input_matrix()
        A = np.column_stack([-S, M[:, 2]])
        x = np.linalg.solve(A, -h - M[:, :2] @ ddz_des)
        return x[:2]

    def initial_state(self, q3: float = 0.2, dq3: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
        z, dz, _ = self.ref(0.0)
        return np.array([*z, q3]), np.array([*dz, dq3])


def test_guard_sign():
    # Ahead of the stance foot (q1 > q2): foot above the ground <=> q1 + q2 < 0.
    r = lcw.PAPER.r
    for q1, q2 in [(0.3, -0.35), (0.3, -0.25), (0.1, -0.5)]:
        height = r * (np.cos(q1) - np.cos(q2))
        assert np.sign(height) == -np.sign(guard(np.array([q1, q2, 0.0])))
    # Moving down on the guard <=> dq1 + dq2 > 0.
    q = np.array([ALPHA, -ALPHA, 0.0])
    assert is_impact(q, np.array([1.0, -0.5, 0.0]))
    assert not is_impact(q, np.array([1.0, -1.5, 0.0]))  # foot rising: no impact
    assert not is_impact(np.array([-ALPHA, ALPHA, 0.0]), np.array([1.0, -0.5, 0.0]))  # foot behind


def test_event_timing_on_constructed_trajectory(walker):
    ctrl = ComputedTorque(walker)
    q0, dq0 = ctrl.initial_state()
    res = simulate(walker, ctrl, q0, dq0, 1, SimulationOptions(check_contact=False))
    assert res.ok, res.message
    step = res.steps[0]
    assert step.duration == pytest.approx(T_STEP, abs=1e-8)
    np.testing.assert_allclose(step.q_pre[:2], [ALPHA, -ALPHA], atol=1e-8)
    np.testing.assert_allclose(step.dq_pre[:2], ctrl.ref(T_STEP)[1], atol=1e-7)
    assert step.step_length == pytest.approx(2 * walker.params.r * np.sin(ALPHA), abs=1e-8)
    # The mid-stance crossing of the ground (q1 = q2) is not an impact: it happened inside the step.
    tr = res.trajectory
    crossing = np.flatnonzero(np.diff(np.sign(tr.q[:, 0] - tr.q[:, 1])))
    assert len(crossing) == 1 and 0.0 < tr.t[crossing[0]] < T_STEP


def test_steps_chain_and_feet_advance(walker):
    """The second step starts from the relabeled post-impact state, one step length further on."""
    ctrl = ComputedTorque(walker)
    q0, dq0 = ctrl.initial_state(q3=0.1, dq3=-0.3)
    res = simulate(walker, ctrl, q0, dq0, 2, SimulationOptions(check_contact=False))
    first = res.steps[0]
    tr = res.trajectory
    second = np.flatnonzero(tr.step == 1)
    assert len(second) > 10  # the second step was integrated (the torso falls later: PD restart)
    np.testing.assert_allclose(tr.q[second[0]], first.q_post)
    np.testing.assert_allclose(tr.dq[second[0]], first.dq_post)
    np.testing.assert_allclose(tr.stance_foot_x[second], first.step_length)
    assert np.all(tr.stance_foot_x[tr.step == 0] == 0.0)
    assert np.all(np.diff(tr.t) >= 0.0)
    assert first.t_start == 0.0 and tr.t[second[0]] == pytest.approx(first.duration)


def test_passive_swing_conserves_energy(walker):
    q0, dq0 = np.array([-0.2, 0.2, 0.05]), np.array([0.9, -1.5, -0.1])
    res = simulate(
        walker, lcw.passive(), q0, dq0, 1, SimulationOptions(check_contact=False, max_step_time=0.3)
    )
    tr = res.trajectory
    assert tr.t[-1] > 0.2
    energy = np.array([walker.energy(q, dq) for q, dq in zip(tr.q, tr.dq, strict=True)])
    assert np.abs(energy - energy[0]).max() < 1e-7  # J; DOP853 at rtol = atol = 1e-10


def test_passive_walker_falls_with_a_clear_status(walker):
    res = simulate(
        walker, lcw.passive(), [-0.3, 0.3, 0.3], [0.5, -0.5, 0.0], 3, SimulationOptions(check_contact=False)
    )
    assert res.status == "fell"
    assert "torso below the hip" in res.message or "hip below" in res.message
    assert res.steps == [] or all(np.isfinite(s.q_post).all() for s in res.steps)
    assert np.all(np.isfinite(res.trajectory.q)) and np.all(np.isfinite(res.trajectory.u))


def test_no_impact_within_time_limit(walker):
    ctrl = ComputedTorque(walker)
    q0, dq0 = ctrl.initial_state()
    res = simulate(walker, ctrl, q0, dq0, 1, SimulationOptions(check_contact=False, max_step_time=0.1))
    assert res.status == "no_impact"
    assert "0.1 s" in res.message


def test_pulling_normal_force_is_reported(walker):
    # Hip speed 4.5 m/s on a 1 m leg: centripetal 20 m/s^2 > g, the foot would have to be pulled down.
    res = simulate(walker, lcw.passive(), [0.0, 0.1, 0.0], [4.5, 0.0, 4.5], 1)
    assert res.status == "lifted_off"
    assert "normal force" in res.message and " N " in res.message


def test_friction_cone_is_checked(walker):
    ctrl = ComputedTorque(walker)
    q0, dq0 = ctrl.initial_state()
    res = simulate(walker, ctrl, q0, dq0, 1, SimulationOptions(mu=1e-3))
    assert res.status == "slipped"
    assert "mu = 0.001" in res.message


def test_non_finite_torque_ends_as_diverged(walker):
    ctrl = FunctionController(lambda t, q, dq: np.array([np.nan, 0.0]) if t > 0.05 else np.zeros(2))
    res = simulate(
        walker, ctrl, [-0.2, 0.2, 0.05], [0.9, -1.5, -0.1], 1, SimulationOptions(check_contact=False)
    )
    assert res.status == "diverged"
    assert np.all(np.isfinite(res.trajectory.q))


def test_bad_initial_state_is_rejected(walker):
    with pytest.raises(ValueError, match="finite 3-vectors"):
        simulate(walker, lcw.passive(), [0.0, np.nan, 0.0], [0, 0, 0], 1)
    with pytest.raises(ValueError, match="SimulationOptions.mu"):
        SimulationOptions(mu=-1.0)
