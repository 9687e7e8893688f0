"""lcw.model.impact and Walker.impact: eq. (7) and the relabeling of eqs. (8)-(10) against mechanics."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import lcw
from lcw.model.impact import RELABEL, constrained_impact, relabel


def _masses_and_velocities(p: lcw.WalkerParameters, q: np.ndarray, dqe: np.ndarray):
    """Point masses' (mass, position, velocity) from plain geometry, the velocities by differentiating the
    positions by hand (d/dt (sin q, cos q) = (cos q, -sin q) dq): exact to rounding. (Central differences
    of the positions carried a round-off of ~1e-16 / h in every velocity, which at 4 rad/s is ~1e-8 J of
    kinetic energy: more than the 1e-6 relative Carnot check allows for a small loss.)"""
    e = lambda a: np.array([np.sin(a), np.cos(a)])  # noqa: E731
    de = lambda a, rate: np.array([np.cos(a), -np.sin(a)]) * rate  # noqa: E731
    foot, dfoot = np.zeros(2), np.asarray(dqe[3:], dtype=float)
    hip = foot + p.r * e(q[0])
    dhip = dfoot + p.r * de(q[0], dqe[0])
    bodies = [
        (p.m, foot + p.r / 2 * e(q[0]), dfoot + p.r / 2 * de(q[0], dqe[0])),
        (p.MH, hip, dhip),
        (p.m, hip - p.r / 2 * e(q[1]), dhip - p.r / 2 * de(q[1], dqe[1])),
        (p.MT, hip + p.l * e(q[2]), dhip + p.l * de(q[2], dqe[2])),
    ]
    return bodies


def _angular_momentum(p: lcw.WalkerParameters, q: np.ndarray, dqe: np.ndarray, point: np.ndarray) -> float:
    total = 0.0
    for mass, x, v in _masses_and_velocities(p, q, dqe):
        d = x - point
        total += mass * (d[0] * v[1] - d[1] * v[0])
    return total


def _kinetic(p: lcw.WalkerParameters, q: np.ndarray, dqe: np.ndarray) -> float:
    return sum(0.5 * mass * v @ v for mass, _, v in _masses_and_velocities(p, q, dqe))


def pre_impact_state(q1: float, q3: float, dq: tuple[float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    return np.array([q1, -q1, q3]), np.array(dq)


PRE_IMPACT = st.tuples(
    st.floats(0.05, 0.7),
    st.floats(-0.6, 1.0),
    st.tuples(st.floats(-4.0, 4.0), st.floats(-4.0, 4.0), st.floats(-4.0, 4.0)),
)


@settings(max_examples=60, deadline=None)
@given(PRE_IMPACT)
def test_impact_laws(walker, state):
    """Foot at rest after impact, angular momentum about the impact point conserved, energy not gained."""
    q, dq = pre_impact_state(*state)
    p = walker.params
    res = walker.impact(q, dq)
    J2 = walker.swing_foot_jacobian(q)
    np.testing.assert_allclose(J2 @ res.dqe_plus, 0.0, atol=1e-10)  # eq. (6): no rebound, no slip
    dqe_minus = np.concatenate([dq, np.zeros(2)])
    landing = walker.swing_foot_position(q)
    L_minus = _angular_momentum(p, q, dqe_minus, landing)
    L_plus = _angular_momentum(p, q, res.dqe_plus, landing)
    assert L_plus == pytest.approx(L_minus, abs=1e-9 * (1 + abs(L_minus)))
    T_minus, T_plus = _kinetic(p, q, dqe_minus), _kinetic(p, q, res.dqe_plus)
    assert T_plus <= T_minus + 1e-9
    # Energy lost = 1/2 (dq- - dq+)^T M_e (dq- - dq+) for a perfectly plastic impact (Carnot).
    d = dqe_minus - res.dqe_plus
    assert T_minus - T_plus == pytest.approx(
        0.5 * d @ walker.extended_mass_matrix(q) @ d, rel=1e-9, abs=1e-11
    )


@settings(max_examples=40, deadline=None)
@given(PRE_IMPACT)
def test_impulse_is_momentum_jump(walker, state):
    """Eq. (4): M_e (dq+ - dq-) = J_2^T lambda; and the linear momentum jump equals the impulse."""
    q, dq = pre_impact_state(*state)
    res = walker.impact(q, dq)
    Me, J2 = walker.extended_mass_matrix(q), walker.swing_foot_jacobian(q)
    dqe_minus = np.concatenate([dq, np.zeros(2)])
    np.testing.assert_allclose(Me @ (res.dqe_plus - dqe_minus), J2.T @ res.impulse, atol=1e-9)
    p = walker.params
    momentum = [sum(m * v for m, _, v in _masses_and_velocities(p, q, v)) for v in (dqe_minus, res.dqe_plus)]
    np.testing.assert_allclose(momentum[1] - momentum[0], res.impulse, atol=1e-9)


@settings(max_examples=40, deadline=None)
@given(PRE_IMPACT)
def test_equals_pinocchio_impulse_dynamics(walker, state):
    q, dq = pre_impact_state(*state)
    res = walker.impact(q, dq)
    model, data = walker.model, walker.model.createData()
    qe = walker.pinocchio_configuration(q)
    fid = model.getFrameId("swing_foot")
    J = pin.computeFrameJacobian(model, data, qe, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[[0, 2], :]
    T = walker._T5
    v_after = pin.impulseDynamics(model, data, qe, T @ np.concatenate([dq, np.zeros(2)]), J, 0.0, 0.0)
    np.testing.assert_allclose(np.linalg.solve(T, v_after), res.dqe_plus, atol=1e-9)
    np.testing.assert_allclose(data.impulse_c, res.impulse, atol=1e-8)


@given(st.lists(st.floats(-3, 3), min_size=6, max_size=6))
def test_relabel_twice_is_identity(values):
    q, dq = np.array(values[:3]), np.array(values[3:])
    q2, dq2 = relabel(*relabel(q, dq))
    np.testing.assert_array_equal(q2, q)
    np.testing.assert_array_equal(dq2, dq)
    np.testing.assert_array_equal(RELABEL @ RELABEL, np.eye(3))


def test_relabeled_state_is_consistent(walker):
    """After eq. (8) the new stance foot is at rest and the new swing foot is the old stance foot."""
    q, dq = np.array([np.pi / 8, -np.pi / 8, 0.5]), np.array([1.2, 0.3, -0.2])
    res = walker.impact(q, dq)
    np.testing.assert_allclose(res.q_plus, [-np.pi / 8, np.pi / 8, 0.5])
    np.testing.assert_allclose(res.dq_plus, RELABEL @ res.dqe_plus[:3])
    # Velocity of the new swing foot, seen from the new (resting) stance foot = trailing-foot velocity.
    v_new_swing = walker.swing_foot_jacobian(res.q_plus)[:, :3] @ res.dq_plus
    np.testing.assert_allclose(v_new_swing, res.trailing_foot_velocity, atol=1e-10)
    # Positions: the old stance foot sits one step behind the new one.
    np.testing.assert_allclose(
        walker.swing_foot_position(res.q_plus), -walker.swing_foot_position(q), atol=1e-12
    )


def test_typical_heel_strike_pushes_up_and_trailing_foot_lifts(walker):
    """Walking-like pre-impact state: legs scissoring, swing foot moving down (dq1 + dq2 > 0)."""
    q, dq = np.array([np.pi / 8, -np.pi / 8, 0.4]), np.array([1.4, 0.2, 0.1])
    res = walker.impact(q, dq)
    assert res.impulse[1] > 0.0
    assert res.friction_ratio < 0.8
    assert res.lifts_off


def _bolt_path() -> Path:
    import importlib.util

    spec = importlib.util.find_spec("cmeel")
    assert spec is not None and spec.origin is not None
    site = Path(spec.origin).parent.parent
    return site / "cmeel.prefix/share/example-robot-data/robots/bolt_description/robots/bolt.urdf"


def test_generic_eq7_on_bolt_equals_pinocchio(rng):
    """The same eq. (7) function on a free-flying point-foot biped from example-robot-data (Bolt)."""
    path = _bolt_path()
    if not path.is_file():
        pytest.skip(f"example-robot-data's Bolt URDF not found at {path}")
    model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    data = model.createData()
    foot = model.getFrameId("FL_FOOT")
    for _ in range(10):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v = rng.uniform(-2, 2, model.nv)
        J = pin.computeFrameJacobian(model, data, q, foot, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3, :]
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        dq_plus, impulse = constrained_impact(M, J, v)
        v_pin = pin.impulseDynamics(model, data, q, v, J, 0.0, 0.0)
        np.testing.assert_allclose(dq_plus, v_pin, atol=1e-9)
        np.testing.assert_allclose(impulse, data.impulse_c, atol=1e-8)
        np.testing.assert_allclose(J @ dq_plus, 0.0, atol=1e-10)


def test_constrained_impact_rejects_bad_input():
    M = np.diag([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="shapes"):
        constrained_impact(M, np.ones((2, 4)), np.zeros(3))
    with pytest.raises(ValueError, match="rank deficient"):
        constrained_impact(M, np.array([[1.0, 0, 0], [2.0, 0, 0]]), np.zeros(3))
    with pytest.raises(np.linalg.LinAlgError):
        constrained_impact(-M, np.eye(3)[:2], np.zeros(3))
