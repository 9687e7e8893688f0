"""lcw.engines on a ground of blocks: MuJoCo's boxes (lcw.engines.mujoco_model), a touchdown on a box's top
at its height and a trip on a box's side face in the engine's records (lcw.engines.mujoco_engine)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.analysis.disturbances import Disturbances
from lcw.analysis.section import from_section
from lcw.controllers import controller
from lcw.engines import MujocoEngine, MujocoSettings, MujocoWalker, simulate_mujoco
from lcw.errors import EngineError
from lcw.model import load_walker
from lcw.model.ground import step_edges
from lcw.sim import SimulationOptions, passive
from lcw.walks import WalkOptions, run_walk


@pytest.fixture(scope="module")
def walker():
    return load_walker()


@pytest.fixture(scope="module")
def rhc(walker):
    return controller("default", walker)


def test_the_blocks_are_boxes_whose_tops_are_a_foot_radius_below_their_heights(walker):
    ground = step_edges([(1.0, -0.01), (1.5, 0.03)])
    mw = MujocoWalker(walker, MujocoSettings(), ground)
    m, radius = mw.model, mw.settings.foot_radius
    assert sorted(mw.ground_geoms.values()) == sorted(ground.heights)
    for geom, height in mw.ground_geoms.items():
        assert m.geom_pos[geom][2] + m.geom_size[geom][2] == pytest.approx(height - radius, abs=1e-12)
    middle = [g for g, h in mw.ground_geoms.items() if h == -0.01][0]
    x0, half = m.geom_pos[middle][0], m.geom_size[middle][0]
    assert (x0 - half, x0 + half) == pytest.approx((1.0, 1.5), abs=1e-12)


def test_a_touchdown_on_a_lower_box_lands_at_its_height(walker, rhc):
    # 1 cm down at 1.0 m, within step 1 (its stance foot at 0.77 m)
    ground = step_edges([(1.0, -0.01)])
    report = run_walk(
        rhc, walker, WalkOptions(steps=3, disturbances=Disturbances(ground=ground)), engine=MujocoEngine()
    )
    res = report.result
    assert len(res.steps) >= 2, res.message
    first, second = res.steps[0], res.steps[1]
    assert first.step_height == 0.0 and second.stance_foot_y == 0.0 and second.step_height == -0.01
    x, y = second.landing_foot
    assert x > 1.0 and y == -0.01
    traj = res.trajectory
    assert np.all(traj.stance_foot_y[traj.step == 1] == 0.0) and np.all(
        traj.stance_foot_y[traj.step == 2] == -0.01
    )
    entry = report.to_json()
    assert entry["disturbances"]["ground"] == ground.to_json() and entry["steps"][1]["step_height"] == -0.01


def test_a_box_face_in_the_swing_foots_way_trips_it(walker, rhc):
    # 8 cm up at 1.0 m: the swing foot of step 1, kept 4.5 cm above its stance foot's level there (the
    # engine's clearance, blind to the ground), comes at it below its top
    ground = step_edges([(1.0, 0.08)])
    res = MujocoEngine().simulate(
        walker,
        rhc.build(walker),
        *from_section(rhc.z_guess),
        3,
        SimulationOptions(ground=ground),
        None,
        rhc.gait.params.step_angle,
    )
    assert res.status == "tripped" and "side face" in res.message and len(res.steps) == 1, res.message


def test_the_ground_must_be_the_models(walker, rhc):
    q0, dq0 = from_section(rhc.z_guess)
    with pytest.raises(EngineError, match="ground of the MuJoCo model"):
        simulate_mujoco(
            MujocoWalker(walker),
            passive(),
            q0,
            dq0,
            1,
            0.39,
            SimulationOptions(ground=step_edges([(1.0, 0.01)])),
        )


def test_a_blind_2_cm_step_down_on_mujoco_walks_with_the_impact_servo_scaled_or_torso_first(walker, rhc):
    """2 cm down 0.3 m into step 2, unknown to the controller, walked from the orbit as the suite walks it:
    the landing on the lower block asks the impact servo for more than the motors' bound (the foot comes down
    at about 1 m/s). Clipped one by one (the default servo), the torques leave the torso more than 1 rad/s
    faster than eq. (7) puts it and the stance foot slips in step 3. Scaled into the bound, or holding the
    torso first (lcw.engines.TorsoServo.saturation), the walk goes on past the steps after it, physical: the
    stance foot within the friction cone (its normal force touches 0 for a tick in some steps, on level
    ground too), |u| within the bound (the impacts' included); torso first, the torso rate after the step
    down is within 0.6 rad/s of eq. (7)'s from the same pre-impact state."""
    from lcw.engines import TorsoServo
    from lcw.walks.orbit import walk_orbit

    orbit = walk_orbit(rhc, walker)
    length = orbit.speed * orbit.period
    ground = step_edges([(2 * length + 0.3, -0.02)])
    q0, dq0 = from_section(orbit.z)
    runs = {}
    for saturation in ("clip", "scale", "weighted"):
        engine = MujocoEngine(MujocoSettings(impact_law=TorsoServo(saturation=saturation)))
        runs[saturation] = engine.simulate(
            walker,
            rhc.build(walker),
            q0,
            dq0,
            6,
            SimulationOptions(mu=rhc.limits.mu, ground=ground),
            None,
            orbit.step_angle,
        )

    def off(run):  # the torso rate after the step down, less eq. (7)'s from the same pre-impact state
        down = run.steps[2]
        return down.dq_post[2] - walker.impact(down.q_pre, down.dq_pre).dq_plus[2]

    clipped = runs.pop("clip")
    assert clipped.status == "slipped" and len(clipped.steps) == 3, clipped.message
    assert off(clipped) > 1.0
    for res in runs.values():
        assert res.status == "walking" and len(res.steps) == 6, res.message
        assert [s.step_height for s in res.steps] == [0.0, 0.0, -0.02, 0.0, 0.0, 0.0]
        for s in res.steps:
            assert s.max_friction_ratio <= rhc.limits.mu * (1 + 1e-6) and s.min_normal_force >= 0.0
            assert np.max(s.max_abs_torque) <= rhc.limits.u_max * (1 + 1e-9)
    assert off(runs["weighted"]) < 0.6 < off(clipped)
