"""lcw.sim.blocks and the simulator on a ground of blocks: the guard on the block under the swing foot, the
impact of eq. (7) with the feet at different heights, the trip on a block's face, both integrators, the
level ground unchanged, and the touchdown sensor's reading of a step."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_same_run

from lcw.analysis.disturbances import Disturbances, SensorNoise
from lcw.baselines import build_hzd, initial_guess
from lcw.errors import ControllerError
from lcw.model.ground import FLAT, Ground, step_edges
from lcw.model.impact import RELABEL, constrained_impact
from lcw.sim import BlockGuard, FootContact, SimulationOptions, StanceAngle, simulate
from lcw.sim.blocks import on_ground, sensed_step_height, swing_foot
from lcw.walks import WalkOptions, run_walk

DOWN = step_edges([(0.3, -0.02)])
"""2 cm down at 0.3 m: within step 0 of the default gait (landing at 0.765 m), where the swing foot is 3.9 mm
up."""


def _walk(spec, walker, ground, steps=2, integrator="auto", check_contact=True):
    """The RHC of ``spec`` from its orbit's post-impact state (no perturbation) on ``ground``."""
    sim = SimulationOptions(
        mu=spec.limits.mu, ground=ground, integrator=integrator, check_contact=check_contact
    )
    return run_walk(spec, walker, WalkOptions(steps=steps, torso_offset=0.0, torso_rate=0.0), simulation=sim)


@pytest.fixture(scope="module")
def flat_walk(walker, rhc_spec):
    return _walk(rhc_spec, walker, FLAT).result


@pytest.fixture(scope="module")
def down_report(walker, rhc_spec):
    """Without the contact checks: the trailing foot does not lift off after this touchdown (its vertical
    speed is -0.1 m/s), which would end the run there."""
    return _walk(rhc_spec, walker, DOWN, check_contact=False)


@pytest.fixture(scope="module")
def down_walk(down_report):
    return down_report.result


def _angular_momentum(walker, q, dqe, point):
    """Angular momentum (kg m^2/s) of the walker's point masses about ``point`` (relative to the stance
    foot), from the plain geometry of lcw.model.walker's state layout (velocities differentiated by hand)."""
    p = walker.params
    e = lambda a: np.array([math.sin(a), math.cos(a)])  # noqa: E731
    de = lambda a, rate: np.array([math.cos(a), -math.sin(a)]) * rate  # noqa: E731
    foot, dfoot = np.zeros(2), np.asarray(dqe[3:], dtype=float)
    hip, dhip = foot + p.r * e(q[0]), dfoot + p.r * de(q[0], dqe[0])
    bodies = [
        (p.m, foot + p.r / 2 * e(q[0]), dfoot + p.r / 2 * de(q[0], dqe[0])),
        (p.MH, hip, dhip),
        (p.m, hip - p.r / 2 * e(q[1]), dhip - p.r / 2 * de(q[1], dqe[1])),
        (p.MT, hip + p.l * e(q[2]), dhip + p.l * de(q[2], dqe[2])),
    ]
    return sum(m * ((x - point)[0] * v[1] - (x - point)[1] * v[0]) for m, x, v in bodies)


def test_a_touchdown_on_a_lower_block_is_later_and_lower(walker, flat_walk, down_walk):
    flat, down = flat_walk.steps[0], down_walk.steps[0]
    assert down.duration > flat.duration + 0.05 and down.step_length > flat.step_length + 0.1
    # the guard: the swing foot at the lower block's height, ahead of the edge
    x, y = swing_foot(down.q_pre, walker.params.r)
    assert y == pytest.approx(-0.02, abs=1e-9) and x == pytest.approx(down.step_length, abs=1e-12) and x > 0.3
    assert down.step_height == -0.02 and down.landing_foot == pytest.approx((down.step_length, -0.02))
    traj = down_walk.trajectory
    assert len(down_walk.steps) == 2 and np.any(traj.step == 1)
    assert np.all(traj.stance_foot_y[traj.step == 0] == 0.0)
    assert np.all(traj.stance_foot_y[traj.step == 1] == -0.02)
    assert down_walk.steps[1].stance_foot_y == -0.02 and down_walk.steps[1].stance_foot_x == down.step_length


def test_the_touchdown_sensor_reads_the_step_from_the_legs(walker, down_report):
    # the height of the new stance foot over the old one from the legs' angles at touchdown: the hand-placed
    # 2 cm drop in step 0, level in step 1, in the walk's JSON beside the ground's own height change
    r = walker.params.r
    steps = down_report.to_json()["steps"]
    assert [s["step_height"] for s in steps] == [-0.02, 0.0]
    assert [s["sensed_step_height"] for s in steps] == pytest.approx([-0.02, 0.0], abs=1e-9)
    q = np.array([-0.35, 0.41, 0.2])
    assert sensed_step_height(q, r) == pytest.approx(-swing_foot(q, r)[1]) and sensed_step_height(q, r) < 0
    assert sensed_step_height(q[[1, 0, 2]], r) == pytest.approx(swing_foot(q, r)[1])  # the pre-impact view
    # through the controller's own noisy measurement, off by the noise on the angles
    noisy = Disturbances(ground=DOWN, noise=SensorNoise(2e-3, 2e-2), seed=3)
    options = WalkOptions(steps=1, torso_offset=0.0, torso_rate=0.0, disturbances=noisy)
    sim = SimulationOptions(mu=0.7, check_contact=False)
    (row,) = run_walk(down_report.spec, walker, options, simulation=sim).rows
    error = row.sensed_step_height - row.record.step_height
    assert row.record.step_height == -0.02 and 1e-6 < abs(error) < 4 * 2e-3 * r * 2


def test_the_impact_on_a_step_is_eq7_of_q_and_dq(walker, closed_form, down_walk):
    s = down_walk.steps[0]
    # the map depends on q, dq only: the flat-ground impact of the same state, which conserves the angular
    # momentum about the landing foot, 2 cm below the stance foot
    imp = walker.impact(s.q_pre, s.dq_pre)
    np.testing.assert_array_equal(s.q_post, imp.q_plus)
    np.testing.assert_array_equal(s.dq_post, imp.dq_plus)
    landing = np.array(swing_foot(s.q_pre, walker.params.r))
    dqe_minus = np.concatenate([s.dq_pre, np.zeros(2)])
    before = _angular_momentum(walker, s.q_pre, dqe_minus, landing)
    after = _angular_momentum(walker, s.q_pre, imp.dqe_plus, landing)
    assert after == pytest.approx(before, abs=1e-9 * (1 + abs(before)))
    np.testing.assert_allclose(walker.swing_foot_jacobian(s.q_pre) @ imp.dqe_plus, 0.0, atol=1e-10)
    # the closed-form model's eq. (7) at the same state
    q = s.q_pre
    dq_plus, _ = constrained_impact(
        closed_form.extended_mass_matrix(q), closed_form.swing_foot_jacobian(q), dqe_minus
    )
    np.testing.assert_allclose(RELABEL @ dq_plus[:3], s.dq_post, atol=1e-9)


def test_python_and_compiled_paths_agree_on_a_step_down(walker, rhc_spec, down_walk):
    scipy = _walk(rhc_spec, walker, DOWN, integrator="scipy", check_contact=False).result
    assert scipy.stats["compiled_segments"] == 0 and down_walk.stats["scipy_segments"] == 0
    assert_same_run(scipy, down_walk, state_tol=1e-8, effort_tol=1e-5, same_message=True)
    for a, b in zip(scipy.steps, down_walk.steps, strict=True):
        assert a.step_height == b.step_height and a.step_length == pytest.approx(b.step_length, abs=1e-8)


@pytest.mark.parametrize("integrator", ["compiled", "scipy"])
def test_a_block_face_where_the_foot_passes_low_trips_it(walker, rhc_spec, integrator):
    # 1 cm up at 0.1 m: the swing foot passes there 0.6 mm above the stance foot's level
    res = _walk(rhc_spec, walker, step_edges([(0.1, 0.01)]), integrator=integrator).result
    assert res.status == "tripped" and not res.steps
    assert (
        "struck the vertical face of the block at x = 0.1000 m" in res.message
        and "cm below its top" in res.message
    )
    x, y = swing_foot(res.trajectory.q[-1], walker.params.r)
    assert x == pytest.approx(0.1, abs=1e-9) and 0.0 < y < 0.01


def test_a_face_just_ahead_of_the_stance_foot_is_not_hidden(walker, rhc_spec):
    # 3 cm ahead of the stance foot the full-length swing foot is still under the stance foot's level (the
    # telescope covers it): the block's face there is struck all the same
    res = _walk(rhc_spec, walker, step_edges([(0.03, 0.01)])).result
    assert res.status == "tripped" and "x = 0.0300 m" in res.message


def test_level_stretches_are_the_level_ground_bit_for_bit(walker, rhc_spec, flat_walk):
    for ground, height in ((step_edges([(50.0, 0.1)]), 0.0), (Ground((), (0.3,)), 0.3)):
        res = _walk(rhc_spec, walker, ground).result
        assert res.status == flat_walk.status and len(res.steps) == len(flat_walk.steps)
        for a, b in zip(res.steps, flat_walk.steps, strict=True):
            assert a.duration == b.duration and a.stance_foot_y == height and a.step_height == 0.0
            assert np.array_equal(a.q_pre, b.q_pre) and np.array_equal(a.dq_post, b.dq_post)
        assert np.array_equal(res.trajectory.q, flat_walk.trajectory.q)


def test_blocks_at_one_height_are_the_level_ground(walker, rhc_spec, flat_walk):
    # edges within reach but no change: the guards on blocks, not the level ones, find the same impacts
    res = _walk(rhc_spec, walker, Ground((0.2, 0.5, 1.0, 1.6), (0.0,) * 5)).result
    assert_same_run(res, flat_walk, state_tol=1e-10, effort_tol=1e-6, same_message=True)
    hzd = build_hzd(walker)
    q0, dq0 = initial_guess(walker)
    runs = [
        simulate(walker, build_hzd(walker), q0, dq0, 2, SimulationOptions(ground=g))
        for g in (FLAT, Ground((0.3, 0.9), (0.0, 0.0, 0.0)))
    ]
    assert_same_run(*runs, state_tol=1e-10, effort_tol=1e-6, same_message=True)
    # and the HZD, whose swing foot stays at the ground's level, trips on a 1 cm step up
    up = simulate(walker, hzd, q0, dq0, 2, SimulationOptions(ground=step_edges([(0.5, 0.01)])))
    assert up.status == "tripped" and "x = 0.5000 m" in up.message


def test_guards_on_blocks(walker, rng):
    local = step_edges([(0.5, -0.03), (1.4, 0.02)]).local(0.0, 0.0, 2.02)
    contact, angle = on_ground(FootContact(), local), on_ground(StanceAngle(math.pi / 8), local)
    assert isinstance(contact, BlockGuard) and contact.tolerance == 1e-9 and angle.tolerance == 1e-3
    assert on_ground(FootContact(), FLAT.local(0.0, 0.0, 2.02)) == FootContact()
    r = walker.params.r
    for _ in range(50):  # over the stance foot's block, away from its edges, the level guards' zero sets
        q1 = rng.uniform(-0.3, 0.3)
        q = np.array([q1, -q1 + rng.uniform(-0.05, 0.05), 0.0])
        if abs(swing_foot(q, r)[0]) < 0.4:
            assert contact.value(q, r) == pytest.approx(math.sin((q[0] + q[1]) / 2))
            assert angle.value(q, r) == pytest.approx(StanceAngle(math.pi / 8).value(q, r), abs=1e-15)
    # the second guard of the foot contact: the other blocks, zero on the lower block's top
    q = np.array([0.4, -math.acos(math.cos(0.4) + 0.03 / r), 0.0])
    assert swing_foot(q, r)[0] > 0.5 and swing_foot(q, r)[1] == pytest.approx(-0.03)
    assert contact.second_value(q, r) == pytest.approx(0.0, abs=1e-12) and angle.second_value(q, r) is None

    class Other:
        tolerance = 1e-9

        def value(self, q, r):
            return q[0]

        def kernel_args(self):
            return None

    with pytest.raises(ControllerError, match="FootContact or StanceAngle"):
        on_ground(Other(), local)
