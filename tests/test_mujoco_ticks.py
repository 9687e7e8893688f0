"""lcw.engines.mujoco_ticks: the MuJoCo engine's ticks between two calls of the controller, compiled, against
the same ticks in Python (the engine's own loop, MujocoSettings(compiled_ticks=False)), and the raw views of
MuJoCo's data they read against the bindings."""

from __future__ import annotations

import json

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

import mujoco

from lcw.analysis.section import from_section
from lcw.controllers import controller
from lcw.engines import MujocoEngine, MujocoSettings, MujocoWalker, simulate_mujoco
from lcw.engines.mujoco_ticks import RawData
from lcw.errors import EngineError
from lcw.model import load_walker
from lcw.sim import passive
from lcw.walks import WalkOptions, run_walk


@pytest.fixture(scope="module")
def walker():
    return load_walker()


def _both(spec, walker, steps):
    runs = {}
    for compiled in (False, True):
        engine = MujocoEngine(MujocoSettings(compiled_ticks=compiled))
        runs[compiled] = run_walk(
            spec, walker, WalkOptions(steps=steps, torso_offset=0.03, torso_rate=0.2), engine=engine
        )
    return runs[False], runs[True]


def test_the_compiled_ticks_are_the_python_ticks(walker):
    # The default controller (its law on the estimated point-mass model: the Python torque is the compiled
    # law's) for 3 steps: the same walk bit for bit, its report, every tick of its trajectory, the controller
    # called at the same instants; all but the ticks around the decisions and impacts compiled.
    python, compiled = _both(controller("default", walker), walker, 3)
    a, b = python.to_json(), compiled.to_json()
    a.pop("timing"), b.pop("timing")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    assert python.result.status == "walking" and len(python.rows) == 3
    for name, value in vars(python.result.trajectory).items():
        assert np.array_equal(value, getattr(compiled.result.trajectory, name)), name
    sa, sb = python.result.stats, compiled.result.stats
    assert {k: v for k, v in sa.items() if k != "compiled_ticks"} == {
        k: v for k, v in sb.items() if k != "compiled_ticks"
    }
    assert sa["compiled_ticks"] == 0 and sb["compiled_ticks"] > 0.9 * sb["control_ticks"]
    assert [d.t for d in python.controller.log.decisions] == [d.t for d in compiled.controller.log.decisions]
    # the swing clearance moved the telescopes the same: retracted mid-step, at full length at each touchdown
    swing = python.result.trajectory.retraction[:, 1]
    assert swing.max() > 0.5 * MujocoSettings().retraction.clearance
    ends = [np.flatnonzero(python.result.trajectory.step == k)[-1] for k in range(3)]
    assert np.all(np.abs(swing[ends]) < 0.005)


def test_a_law_with_a_pinocchio_torque_runs_its_compiled_torque(walker):
    # The HZD's torque in Python is Pinocchio's; the compiled ticks take its compiled form, which agrees with
    # it to ~1e-11 relative (tests/test_hzd_law.py). Over its first two steps the same ticks and events, the
    # states to 1e-9 (measured 8e-13 rad/s) and the torques
    # and forces to 1e-6 (measured 1.5e-10 N).
    python, compiled = _both(controller("hzd", walker), walker, 2)
    a, b = python.result, compiled.result
    assert a.status == b.status and len(a.steps) == len(b.steps) and a.message == b.message
    ta, tb = a.trajectory, b.trajectory
    assert np.array_equal(ta.t, tb.t) and np.array_equal(ta.step, tb.step)
    np.testing.assert_allclose(tb.q, ta.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tb.dq, ta.dq, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tb.u, ta.u, rtol=0, atol=1e-6)
    np.testing.assert_allclose(tb.force, ta.force, rtol=0, atol=1e-6)
    np.testing.assert_allclose(tb.retraction, ta.retraction, rtol=0, atol=1e-9)
    assert a.status == "walking" and len(a.steps) == 2
    assert b.stats["compiled_ticks"] > 0.9 * b.stats["control_ticks"]


def test_a_controller_without_a_compiled_law_runs_in_python(walker):
    q0, dq0 = from_section(controller("hzd", walker).z_guess)
    res = simulate_mujoco(MujocoWalker(walker), passive(), q0, dq0, 1, 0.39)
    assert res.stats["control_ticks"] > 0 and res.stats["compiled_ticks"] == 0
    with pytest.raises(EngineError, match="compiled_ticks"):
        MujocoSettings(compiled_ticks=1)


def test_the_raw_views_read_what_the_bindings_read(walker):
    # Over 600 steps of a falling passive walker (contacts come and go): the counts, the time and the
    # contacts' geoms and frames seen through the raw views are the bindings'; mj_step called by address is
    # the bindings' mj_step.
    from lcw.engines.mujoco_ticks import plain_ticks  # noqa: F401 (compiled with the module's kernels)
    from lcw.kernels import njit
    from lcw.kernels.ccall import call_pp

    mw = MujocoWalker(walker)
    d = mw.new_data()
    q0, dq0 = from_section(controller("hzd", walker).z_guess)
    mw.set_state(d, q0, dq0)
    mw.settle(d)
    raw, why = RawData.of(mw, d)
    assert raw is not None, why
    twin = mw.new_data()
    mujoco.mj_copyData(twin, mw.model, d)

    @njit
    def steps(fn, m, data, n):
        for _ in range(n):
            call_pp(fn, m, data)

    seen = set()
    for _ in range(600):
        steps(raw.functions[0], raw.model, raw.data, 1)
        mujoco.mj_step(mw.model, twin)
        assert raw.matches(d)
        seen.add(d.ncon)
        assert np.array_equal(d.qpos, twin.qpos) and np.array_equal(d.qvel, twin.qvel) and d.time == twin.time
    assert len(seen) > 1  # contacts came and went
