"""lcw.engines.mujoco_engine: the impact servo against eq. (7), the default RHC walking 30 steps at MuJoCo's
defaults, and the controller in the loop on MuJoCo producing lcw's step records, trajectory and replay."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.analysis.section import from_section
from lcw.controllers import controller
from lcw.engines import (
    HeldTorques,
    MujocoEngine,
    MujocoSettings,
    MujocoWalker,
    TorsoServo,
    simulate_mujoco,
)
from lcw.errors import EngineError
from lcw.model import load_walker
from lcw.sim import SimulationOptions, VelocityJump, passive
from lcw.walks import WalkOptions, run_walk

STATUSES = ("walking", "fell", "no_impact", "slipped", "lifted_off", "diverged")


@pytest.fixture(scope="module")
def walker():
    return load_walker()


@pytest.fixture(scope="module")
def rhc(walker):
    import argparse

    from lcw.cli import add_controller_arguments, controller_names  # the scripts' default controller

    p = argparse.ArgumentParser()
    add_controller_arguments(p)
    args = p.parse_args([])
    controller_names(p, args)
    return controller(args.controller, walker)


def test_a_short_walk_steps_forward(walker, rhc):
    """The default RHC on MuJoCo for 3 steps: every completed step lands ahead of the stance foot at the
    step length its last decision planned (the default's step end is free: 2 r sin(alpha + d_alpha), to 5 %;
    measured within 3.6 %, the landing foot slides in MuJoCo's impact), the walk moves forward, the run ends
    with a status of the rigid engine's, the telescopes move (the swing leg retracts mid-swing, then lands at
    full length), and the report's JSON names the engine."""
    engine = MujocoEngine()
    report = run_walk(rhc, walker, WalkOptions(steps=3), engine=engine)
    res = report.result
    assert res.engine == "mujoco" and res.status in STATUSES
    assert len(res.steps) >= 1, res.message
    alpha = rhc.gait.params.step_angle
    for record in res.steps:
        last = [d for d in report.controller.decisions if d.step == record.index][-1]
        planned = 2.0 * walker.params.r * math.sin(alpha + last.p[-3])  # the free step end's d_alpha
        assert record.step_length == pytest.approx(planned, rel=0.05)
        assert record.duration == pytest.approx(rhc.gait.step_time, rel=0.1)
        assert record.impulse[1] > 0.0
    assert np.all(np.diff([s.stance_foot_x for s in res.steps] + [res.distance]) > 0)
    assert len(res.contacts) == len(res.steps)
    assert all(c.impact_duration > 0 and c.peak_normal_force > 0 for c in res.contacts)
    # the first step's swing foot, from the legs' kinematics and the measured telescopes, well above the
    # stance foot in mid-step (its progress to the planned step length), and a full-length leg at touchdown
    traj = res.trajectory
    first = traj.step == 0
    q, rho, r = traj.q[first], traj.retraction[first], walker.params.r
    ahead = r * (np.sin(q[:, 0]) - np.sin(q[:, 1]))
    progress = (ahead - ahead[0]) / (2.0 * r * math.sin(alpha) - ahead[0])
    height = (r - rho[:, 0]) * np.cos(q[:, 0]) - (r - rho[:, 1]) * np.cos(q[:, 1])
    mid = (progress > 0.3) & (progress < 0.7)
    clearance = engine.settings.retraction.clearance
    assert mid.any() and np.all(height[mid] > 0.5 * clearance * np.sin(np.pi * progress[mid]))
    assert abs(rho[-1, 1]) < 0.005
    data = report.to_json()
    assert data["engine"] == "mujoco" and "contact" in data["steps"][0]
    if res.status != "walking":
        print(f"MuJoCo walk: {res.message}")  # shown by pytest -rA: the documented gap


def test_replay_shows_mujocos_telescopes(walker, rhc):
    from lcw.visualization import replay_frames

    engine = MujocoEngine()
    q0, dq0 = from_section(rhc.z_guess)
    alpha = rhc.gait.params.step_angle
    res = engine.simulate(walker, rhc.build(walker), q0, dq0, 1, None, None, alpha)
    frames = replay_frames(walker, res.trajectory, res.steps)
    moved = np.clip(res.trajectory.retraction[frames.sample, 1], 0.0, walker.telescope_retraction)
    assert np.allclose(frames.retraction, moved)
    assert frames.retraction.max() > 0.5 * engine.settings.retraction.clearance


def test_bad_runs_are_rejected(walker, rhc):
    mw = MujocoWalker(walker)
    q0, dq0 = from_section(rhc.z_guess)
    push = SimulationOptions(jumps=(VelocityJump(0, 0.2, lambda q, dq: dq),))
    with pytest.raises(EngineError, match="jumps"):
        simulate_mujoco(mw, passive(), q0, dq0, 1, 0.39, push)
    with pytest.raises(EngineError, match="step_angle"):
        simulate_mujoco(mw, passive(), q0, dq0, 1, -1.0)
    with pytest.raises(EngineError, match="initial state"):
        simulate_mujoco(mw, passive(), [np.nan, 0, 0], dq0, 1, 0.39)


def test_passive_walker_falls_with_a_clear_status(walker, rhc):
    q0, dq0 = from_section(rhc.z_guess)
    res = simulate_mujoco(MujocoWalker(walker), passive(), q0, dq0, 2, 0.39)
    assert (
        res.status in ("fell", "slipped", "lifted_off", "no_impact")
        and f"step {len(res.steps)}" in res.message
    )
    assert np.all(np.isfinite(res.trajectory.q))


def test_the_impact_servo_lands_on_the_rigid_impact_map(walker, rhc):
    """MuJoCo's 40 ms impact at its default contact, against eq. (7) applied to the measured pre-impact state:
    holding the last torques through it leaves the torso's rate more than 0.5 rad/s off the rigid map's (or
    the walker does not come through the impact: the feet bounce off the ground); the default servo, by
    time, ends the impact within 0.1 rad/s of it, with the torso turned on at that rate while the stance leg
    turned little; the servo by the stance leg's turn ends it with the torso within 0.03 rad of the rigid
    map's post-impact state moved on by that turn (its rate then farther off)."""
    out = {}
    laws = (("held", HeldTorques()), ("time", TorsoServo()), ("stance", TorsoServo(phase="stance")))
    for name, law in laws:
        report = run_walk(
            rhc, walker, WalkOptions(steps=1), engine=MujocoEngine(MujocoSettings(impact_law=law))
        )
        if not report.result.steps:  # the first impact never ended
            out[name] = (math.inf, math.inf, math.inf)
            continue
        step = report.result.steps[0]
        rigid = walker.impact(step.q_pre, step.dq_pre)
        turned = (step.q_post[0] - rigid.q_plus[0]) / rigid.dq_plus[0]  # s at the post-impact stance rate
        out[name] = (
            abs(step.dq_post[2] - rigid.dq_plus[2]),
            abs(step.q_post[2] - (rigid.q_plus[2] + rigid.dq_plus[2] * turned)),
            report.torso_errors[0],
        )
    assert out["held"][0] > 0.5 and out["time"][0] < 0.1, out
    assert out["stance"][1] < 0.03 < out["time"][1], out


def test_the_default_rhc_walks_30_steps_on_mujoco(walker, rhc):
    """The goal of the sim-to-sim check: the default RHC (its model lcw's rigid one) walks 30 steps from the
    perturbed orbit on MuJoCo at its default contact and a 1 ms step, with the controller's torques within the
    bound between impacts (MuJoCo clamps the impact servo's) and the speed within 10 % of the rigid run's."""
    from lcw.studies.sim_to_sim import gap

    rigid, mujoco = gap(rhc, walker, WalkOptions(steps=30))
    assert rigid.status == "walking" and rigid.steps == 30
    assert mujoco.status == "walking" and mujoco.steps == 30, mujoco.message
    assert mujoco.step_peak_torque <= rhc.limits.u_max * (1 + 1e-9)
    assert mujoco.peak_torque <= rhc.limits.u_max * (1 + 1e-9)
    assert mujoco.speed == pytest.approx(rigid.speed, rel=0.1)
