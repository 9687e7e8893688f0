"""lcw.engines.mujoco_model: the URDF loaded by MuJoCo is lcw's walker (masses, eq. 1's dynamics, the paper's
motors), and bad settings are rejected by name."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip(
    "mujoco", reason="the MuJoCo engine needs the mujoco package (pip install -e '.[mujoco]')"
)

from lcw.engines import MujocoSettings, MujocoWalker, SwingClearance, cross_check
from lcw.errors import EngineError
from lcw.model import load_walker


@pytest.fixture(scope="module")
def walker():
    return load_walker()


@pytest.fixture(scope="module")
def mujoco_walker(walker):
    return MujocoWalker(walker)


def test_total_mass_is_the_urdfs(walker, mujoco_walker):
    p = walker.params
    assert mujoco_walker.total_mass == pytest.approx(2 * p.m + p.MH + p.MT, abs=1e-8)


def test_pinned_dynamics_equal_pinocchio_at_100_states(walker, mujoco_walker):
    """MuJoCo's mass matrix and bias, feet pinned, mapped to the paper's coordinates, equal eq. (1) of lcw's
    Pinocchio model to 1e-6 (kg m^2, N m) at 100 random states."""
    worst = cross_check(walker, mujoco_walker, states=100, seed=1)
    assert worst["mass_matrix"] < 1e-6
    assert worst["bias"] < 1e-6
    assert worst["mass_matrix_scale"] > 1.0 and worst["bias_scale"] > 10.0  # the comparison is not of zeros


def test_hip_motors_are_the_papers(walker, mujoco_walker):
    """The two tendon motors give the generalized forces S u of eq. (1) with either leg in stance."""
    import mujoco

    rng = np.random.default_rng(2)
    mw = mujoco_walker
    data = mw.new_data()
    E = {"A": np.array([[1.0, 0, 0], [1, 1, 0], [1, 0, 1]])}
    E["B"] = E["A"][[1, 0, 2]]
    dofs = [mw.dof[n] for n in ("stance_pivot", "swing_hip", "torso_hip")]
    for stance in ("A", "B"):
        u = rng.uniform(-100.0, 100.0, 2)
        mw.set_state(data, rng.uniform(-0.3, 0.3, 3), np.zeros(3))
        for leg, torque in mw.motor_commands(u, stance).items():
            data.ctrl[mw.motor[leg]] = torque
        mujoco.mj_forward(mw.model, data)
        # joint forces tau on the joint angles phi, q = E phi: generalized forces on q are E^-T tau
        Q = np.linalg.solve(E[stance].T, data.qfrc_actuator[dofs])
        assert np.allclose(Q, walker.input_matrix() @ u, atol=1e-9)


def test_paper_state_round_trip(mujoco_walker):
    data = mujoco_walker.new_data()
    q, dq = np.array([-0.3, 0.35, 0.6]), np.array([0.8, -0.2, 2.9])
    mujoco_walker.set_state(data, q, dq, foot_x=1.5)
    q_a, dq_a = mujoco_walker.paper_state(data, "A")
    q_b, dq_b = mujoco_walker.paper_state(data, "B")
    assert np.allclose(q_a, q) and np.allclose(dq_a, dq)
    assert np.allclose(q_b, q[[1, 0, 2]]) and np.allclose(dq_b, dq[[1, 0, 2]])
    assert data.site_xpos[mujoco_walker.foot_site["A"]][0] == pytest.approx(1.5)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"timestep": 0.0}, "timestep"),
        ({"control_rate": -1.0}, "control_rate"),
        ({"contact_timeconst": float("nan")}, "contact_timeconst"),
        ({"foot_radius": 0.5}, "foot_radius"),
        ({"integrator": "Verlet"}, "integrator"),
        ({"timestep": 0.0003}, "whole number"),
    ],
)
def test_bad_settings_are_named(kwargs, field):
    with pytest.raises(EngineError, match=field):
        MujocoSettings(**kwargs)


def test_swing_clearance_settings():
    with pytest.raises(EngineError, match="clearance"):
        SwingClearance(clearance=-0.01)
    with pytest.raises(EngineError, match="clearance"):
        SwingClearance(clearance=math.nan)
    with pytest.raises(EngineError, match="lead"):
        SwingClearance(lead=0.5)
    with pytest.raises(EngineError, match="SwingClearance"):
        MujocoSettings(retraction=0.05)
