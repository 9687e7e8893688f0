"""lcw.engines.impact_law: the torso servo's torques give, by lcw's forward dynamics (Pinocchio's ABA, not the
servo's own mass-matrix solve), the accelerations of its PD law towards eq. (7)'s post-impact state, moving
on with the time or with the stance leg; beyond the motors' bound, the bounded torques closest to them, the
torso's first; held torques are held; bad settings are rejected by name. (On MuJoCo:
tests/test_mujoco_engine.py, tests/test_mujoco_ground.py.)"""

from __future__ import annotations

import numpy as np
import pytest

from lcw.analysis.section import from_section
from lcw.engines import HeldTorques, MujocoSettings, TorsoServo
from lcw.engines.impact_law import bounded_torques
from lcw.errors import EngineError
from lcw.model import load_walker
from lcw.model.impact import relabel


@pytest.fixture(scope="module")
def walker():
    return load_walker()


@pytest.fixture(scope="module")
def pre_impact(walker):
    """A pre-impact state: the relabeled post-impact posture of a symmetric step, legs swinging into it."""
    q, dq = from_section([-0.39269908, 0.58758724, 0.81096546, -0.25312165, 2.91358755])
    q_pre, _ = relabel(q, dq)
    return q_pre, np.array([1.36, -0.96, 1.19])


@pytest.mark.parametrize("phase", ["time", "stance"])
def test_servo_torques_give_the_pd_accelerations(walker, pre_impact, phase):
    """Towards the reference moving on from eq. (7)'s post-impact state with the time since the touchdown, or
    with the stance leg's turn since it (the rates scaled by the stance leg's own)."""
    law = TorsoServo(natural_frequency=40.0, damping_ratio=0.8, min_duration=0.02, phase=phase)
    q_pre, dq_pre = pre_impact
    phase_law = law.begin(walker, 1.0, q_pre, dq_pre, np.zeros(2))
    rigid = walker.impact(q_pre, dq_pre)
    assert phase_law.min_duration == 0.02
    rng = np.random.default_rng(3)
    kp, kd = 40.0**2, 2 * 0.8 * 40.0
    for _ in range(20):
        t = 1.0 + rng.uniform(0.0, 0.04)
        q = rigid.q_plus + rng.uniform(-0.05, 0.05, 3)
        dq = rigid.dq_plus + rng.uniform(-1.0, 1.0, 3)
        u = phase_law.torque(t, q, dq)
        ddq = walker.forward_dynamics(q, dq, u)
        if phase == "time":
            s, scale = t - 1.0, 1.0
        else:
            s = max(0.0, (q[0] - rigid.q_plus[0]) / rigid.dq_plus[0])
            scale = max(0.0, dq[0]) / rigid.dq_plus[0]
        q_ref = rigid.q_plus + rigid.dq_plus * s
        want = -kp * (q - q_ref) - kd * (dq - scale * rigid.dq_plus)
        np.testing.assert_allclose(ddq[1:], want[1:], rtol=1e-9, atol=1e-7)


def test_servo_is_at_rest_on_the_rigid_post_impact_state(walker, pre_impact):
    """At the touchdown on eq. (7)'s post-impact state the law asks for no acceleration of the swing leg and
    the torso: it only holds what the rigid impact would have given."""
    q_pre, dq_pre = pre_impact
    rigid = walker.impact(q_pre, dq_pre)
    for phase in ("time", "stance"):
        law = TorsoServo(phase=phase).begin(walker, 0.0, q_pre, dq_pre, np.zeros(2))
        u = law.torque(0.0, rigid.q_plus, rigid.dq_plus)
        ddq = walker.forward_dynamics(rigid.q_plus, rigid.dq_plus, u)
        np.testing.assert_allclose(ddq[1:], 0.0, atol=1e-8)


def _cost(A, c, w, u):
    r = A @ u - c
    return float(r @ (w * r))


def test_bounded_torques_are_the_least_squares_within_the_bound():
    """Within the bound: the exact solution of A u = c; beyond it: a u within the bound whose weighted cost is
    no larger than at any point of a fine grid of the box (the convex problem's minimizer)."""
    rng = np.random.default_rng(5)
    grid = np.linspace(-1.0, 1.0, 401)
    U = np.stack(np.meshgrid(grid, grid), axis=-1).reshape(-1, 2)
    for _ in range(30):
        A = rng.normal(size=(2, 2)) + 2.0 * np.eye(2)
        w = rng.uniform(0.01, 1.0, 2)
        inside = rng.uniform(-0.9, 0.9, 2)
        np.testing.assert_allclose(bounded_torques(A, A @ inside, w, 1.0), inside, atol=1e-12)
        c = A @ rng.uniform(-4.0, 4.0, 2)
        u = bounded_torques(A, c, w, 1.0)
        assert np.all(np.abs(u) <= 1.0)
        R = U @ A.T - c
        assert _cost(A, c, w, u) <= np.min(np.sum(w * R * R, axis=1)) + 1e-12


def test_beyond_the_bound_the_servo_holds_the_torso_first(walker, pre_impact):
    """A landing the bound cannot stop (the swing leg and the torso 3 rad/s off eq. (7)'s post-impact rates):
    weighted, the torques are within the bound, and the torso's acceleration is closer to the PD law's than
    with the law's torques clipped one by one, or with the swing leg weighed alike; scaled, they are the law's
    times one factor, the larger at the bound; clipped (the default), they are the law's, which the engine
    clips."""
    q_pre, dq_pre = pre_impact
    rigid = walker.impact(q_pre, dq_pre)
    q, dq = rigid.q_plus.copy(), rigid.dq_plus + np.array([0.0, 3.0, 3.0])
    free = TorsoServo().begin(walker, 0.0, q_pre, dq_pre, np.zeros(2))
    want = walker.forward_dynamics(q, dq, free.torque(0.0, q, dq))[2]
    bound = 150.0
    assert np.max(np.abs(free.torque(0.0, q, dq))) > bound  # the law asks for more than the bound

    def torso_miss(u):
        return abs(walker.forward_dynamics(q, dq, u)[2] - want)

    default = TorsoServo().begin(walker, 0.0, q_pre, dq_pre, np.zeros(2), bound=bound).torque(0.0, q, dq)
    np.testing.assert_array_equal(default, free.torque(0.0, q, dq))
    first = TorsoServo(saturation="weighted").begin(walker, 0.0, q_pre, dq_pre, np.zeros(2), bound=bound)
    first = first.torque(0.0, q, dq)
    alike = TorsoServo(saturation="weighted", swing_weight=1.0)
    alike = alike.begin(walker, 0.0, q_pre, dq_pre, np.zeros(2), bound=bound)
    alike_u = alike.torque(0.0, q, dq)
    clipped = np.clip(free.torque(0.0, q, dq), -bound, bound)
    assert np.all(np.abs(first) <= bound + 1e-9) and np.all(np.abs(alike_u) <= bound + 1e-9)
    assert torso_miss(first) < torso_miss(alike_u) < torso_miss(clipped)
    scaled = TorsoServo(saturation="scale").begin(walker, 0.0, q_pre, dq_pre, np.zeros(2), bound=bound)
    scaled_u, law_u = scaled.torque(0.0, q, dq), free.torque(0.0, q, dq)
    np.testing.assert_allclose(scaled_u, law_u * bound / np.max(np.abs(law_u)), rtol=1e-12)
    assert np.max(np.abs(scaled_u)) == pytest.approx(bound, rel=1e-12)


def test_held_torques_are_held(walker, pre_impact):
    phase = HeldTorques().begin(walker, 0.0, *pre_impact, np.array([12.0, -3.0]))
    assert phase.min_duration == 0.0
    np.testing.assert_array_equal(phase.torque(0.01, *pre_impact), [12.0, -3.0])


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("natural_frequency", 0.0),
        ("damping_ratio", -1.0),
        ("min_duration", -0.01),
        ("natural_frequency", float("nan")),
        ("min_duration", 2.0),
        ("phase", "clock"),
        ("swing_weight", 0.0),
        ("swing_weight", 1.5),
        ("saturation", "cut"),
    ],
)
def test_bad_servo_settings_are_named(field, value):
    with pytest.raises(EngineError, match=f"TorsoServo.{field}"):
        TorsoServo(**{field: value})


def test_a_bad_bound_is_named(walker, pre_impact):
    with pytest.raises(EngineError, match="bound"):
        TorsoServo().begin(walker, 0.0, *pre_impact, np.zeros(2), bound=0.0)


def test_settings_take_only_an_impact_law():
    assert isinstance(MujocoSettings().impact_law, TorsoServo)
    with pytest.raises(EngineError, match="MujocoSettings.impact_law"):
        MujocoSettings(impact_law="hold")
