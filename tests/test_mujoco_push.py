"""lcw.engines.mujoco_pushes: a push on MuJoCo is a force over a short window, whose impulse is the push's,
timed from the actual start of its step; the walk's records say when it acted, or why not."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.analysis.disturbances import Disturbances, Push, point_position
from lcw.controllers import controller
from lcw.engines import PUSH_WINDOW, MujocoEngine, MujocoWalker, PushForces, simulate_mujoco
from lcw.errors import EngineError
from lcw.model import load_walker
from lcw.sim import SimulationOptions, VelocityJump, passive
from lcw.walks import WalkOptions, run_walk

ROOT = Path(__file__).resolve().parent.parent
Q0 = np.array([0.35, -0.35, 0.6])  # mid-stance, leg A on the ground (rad)
DQ0 = np.array([1.4, -1.0, 0.5])  # (rad/s)


@pytest.fixture(scope="module")
def walker():
    return load_walker()


@pytest.fixture(scope="module")
def mw(walker):
    return MujocoWalker(walker)


def _momentum(mw, data) -> float:
    """The walker's horizontal linear momentum (N s) at data's state."""
    mj = mw.mujoco
    mj.mj_forward(mw.model, data)  # the velocities of this state (not of the last step's start)
    mj.mj_subtreeVel(mw.model, data)
    return float(data.subtree_linvel[0][0] * mw.total_mass)


@pytest.mark.parametrize("point", ["hip", "torso"])
def test_the_force_delivers_the_impulse_and_the_momentum_balances(walker, mw, point):
    """A 3 N s push on MuJoCo's walker standing on leg A: the applied force integrates to the impulse
    exactly, acts at the point lcw's rigid engine pushes (the hip joint, the torso mass), and over the window
    the walker's horizontal momentum changes by the impulse plus the ground's measured horizontal impulse
    on the feet. Gravity is vertical and the feet's contacts are the only other external forces, so the
    balance holds up to MuJoCo's step: its semi-implicit step changes M(q_n) dq, not the momentum at the
    next configuration, by an O(dt) centripetal residual, about 1e-3 N s per 1 ms step at this state; 0.01 N s
    bounds it over the window's 5 steps, a third of a percent of the impulse, while one step of the force
    missing would be 0.6 N s and one step of the ground's impulse about 0.4 N s."""
    mj = mw.mujoco
    data = mw.new_data()
    mw.set_state(data, Q0, DQ0)
    mw.settle(data)
    impulse, time = 3.0, 0.002
    pushes = PushForces(mw, (Push(point, impulse, 0, time).jump(walker),))
    body = mw.torso_body if point == "torso" else mw.hip_body
    tick = mw.settings.tick
    p0, applied, ticks = None, 0.0, 0
    while True:
        q, dq = mw.paper_state(data, "A")
        pushes.tick(data, 0, float(data.time), 0.0, q, dq)
        if pushes.records:
            break
        if pushes.active:
            if p0 is None:
                p0 = _momentum(mw, data)
                assert float(data.time) >= time - 1e-9
                mj.mj_forward(mw.model, data)
                foot = data.site_xpos[mw.foot_site["A"]][[0, 2]]
                at = data.xipos[body][[0, 2]] - foot
                # the rigid engine's point, but for the stance telescope's compression under the load
                squeeze = abs(float(data.qpos[mw.qpos["stance_telescope"]]))
                assert squeeze < 1e-3
                assert np.linalg.norm(at - point_position(walker, q, point)) <= squeeze + 1e-9
                # the force acts at the body's centre of mass there: no moment
                assert np.all(data.xfrc_applied[body, 3:] == 0.0)
            applied += float(data.xfrc_applied[body, 0]) * tick
            assert data.xfrc_applied[body, 2] == 0.0  # horizontal
            ticks += 1
        pushes.step(data)
    p1 = _momentum(mw, data)
    (record,) = pushes.records
    assert applied == pytest.approx(impulse, rel=1e-12)
    assert ticks == round(PUSH_WINDOW / tick) and record.window == pytest.approx(PUSH_WINDOW)
    assert record.ground_impulse[1] > 0.0  # the stance foot is loaded throughout
    assert p1 - p0 - record.ground_impulse[0] == pytest.approx(impulse, abs=0.01)
    assert np.all(data.xfrc_applied == 0.0)  # cleared after the window


def test_a_jump_without_its_impulse_is_refused(mw):
    push = SimulationOptions(jumps=(VelocityJump(0, 0.2, lambda q, dq: dq),))
    with pytest.raises(EngineError, match="jumps.*point and impulse"):
        simulate_mujoco(mw, passive(), Q0, DQ0, 1, 0.8, push)


def test_a_push_acts_after_the_actual_step_start_and_a_later_one_does_not(walker):
    """The HZD controller on MuJoCo for at most 2 steps, a push in step 1 and one in step 4: the first acts at
    its time after step 1's actual start (the touchdown that ended step 0, not the nominal step time), at
    the first control tick at or after it, for the window; the second is reported as not applied, the run
    having ended before its step."""
    spec = controller("hzd", walker)
    time = 0.2
    pushes = (Push("hip", 1.0, 1, time), Push("hip", 1.0, 4, time))
    report = run_walk(
        spec, walker, WalkOptions(steps=2, disturbances=Disturbances(pushes=pushes)), engine=MujocoEngine()
    )
    res = report.result
    assert len(res.steps) >= 1, res.message
    start = res.steps[0].t_start + res.steps[0].duration  # step 1's actual start: its touchdown
    tick = MujocoEngine().settings.tick
    assert abs(start - report.orbit.period) > tick  # not the nominal step time
    first, later = report.pushes
    assert first["engine"] == "mujoco" and first["applied"]
    # at the first tick at or after it, as the engine compares times: within 1e-9 s of MuJoCo's summed clock
    assert -1e-9 <= first["at_s"] - (start + time) < tick + 1e-9
    assert first["window_s"] == pytest.approx(PUSH_WINDOW)
    assert first["ground_impulse_Ns"][1] > 0.0
    (jump,) = res.jumps
    assert jump.index == 0 and jump.step == 1 and jump.t == first["at_s"]
    assert later["applied"] is False and "before step 4" in later["why"]


def test_walk_script_pushes_on_mujoco(tmp_path):
    """scripts/walk.py --engine mujoco --push runs end to end and its JSON says the push acted on MuJoCo."""
    out = tmp_path / "walk.json"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    argv = ["--engine", "mujoco", "--controller", "hzd", "--steps", "2", "--push", "hip:1:1:0.2"]
    proc = subprocess.run(
        [sys.executable, str(ROOT / "scripts" / "walk.py"), *argv, "--no-viz", "--json", str(out)],
        capture_output=True,
        text=True,
        timeout=600,
        env=env,
    )
    assert proc.returncode in (0, 1), proc.stderr
    assert "Traceback" not in proc.stderr
    (push,) = json.loads(out.read_text())["disturbances"]["pushes"]
    assert push["engine"] == "mujoco" and push["applied"] and push["window_s"] == pytest.approx(PUSH_WINDOW)
