"""The RHC against pushes (docs/disturbance-rejection.md): a free step end (eq. 12's S2^f as a decision
variable, :class:`lcw.rhc.FreeStepEnd`) on the 1-step horizon, with the look-ahead term on the post-impact
state (:class:`lcw.rhc.LookAhead`, lcw.rhc.terms) and the full-state first guess
(:class:`lcw.rhc.FullStateGuess`, lcw.rhc.guesses).

Checks: range checks; the look-ahead's linearization (the torso after the next impact in the post-impact
state, on the designed orbit) against finite differences of the nonlinear prediction; the options leave the
designed orbit alone (post-impact state within 1e-6 of the gait's, the end parameters zero, the same
torques); a mid-step torso push that the default RHC does not recover is recovered with them, with the
stance reaction recomputed from the plant's dynamics (ABA, then eq. 2) inside the friction cone and
|u| <= u_max throughout, and the recovery is a foot placement: the pushed step is shorter (push backward)
or longer (push forward) than the designed one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.disturbances import Push
from lcw.analysis.poincare import to_section
from lcw.analysis.recovery import run_push
from lcw.errors import ControllerError
from lcw.planning.reference import ReferenceFamily
from lcw.rhc import (
    FreeStepEnd,
    FullStateGuess,
    LookAhead,
    RHCController,
    RHCSettings,
    TorqueChange,
    TwoStepHorizon,
)
from lcw.rhc.terms import LookAheadTerm
from lcw.sim import SimulationOptions

PROFILE = RHCSettings(
    step_end=FreeStepEnd(weight=0.3),
    objective=(TorqueChange(), LookAhead(weight=1.0)),
    first_guess=FullStateGuess(),
)
"""The push profile ``rhc-p``."""

MID_STEP = 0.4000000000000896
"""The push instant of the disturbance suite (half the orbit's period, just after the decision at 0.4 s)."""


def test_settings_are_range_checked():
    for bad in (-1.0, 0.0, math.inf, math.nan):
        with pytest.raises(ControllerError, match="LookAhead.weight"):
            LookAhead(weight=bad)
    with pytest.raises(ControllerError, match="LookAhead is for a one-step horizon"):
        RHCSettings(horizon=TwoStepHorizon(), objective=(LookAhead(),))
    with pytest.raises(ControllerError, match="one-step horizon needs FreeStepEnd.weight > 0"):
        RHCSettings(step_end=FreeStepEnd(weight=0.0))


def test_next_step_linearization_matches_finite_differences(walker, default_gait):
    """J_s, J_x of the look-ahead = central differences of the nonlinear prediction of the next step (its
    p = 0 reference from a perturbed post-impact state to S2^f, torso after its impact)."""
    gait = default_gait
    c = RHCController(walker, gait, PROFILE)
    _, J_s, J_x, _ = c.model.linearization.full_state()
    fam = ReferenceFamily()  # the p = 0 member is the same cubic for every family

    def psi_plus(ds: np.ndarray, dx: np.ndarray) -> np.ndarray:
        ref = fam.build(
            0.0,
            gait.step_time,
            gait.q_plus[:2] + ds[:2],
            gait.dq_plus[:2] + ds[2:],
            None,
            gait.z2_final,
            gait.dz2_final,
        )
        return c.belief.predictor.predict(ref, np.asarray(gait.torso_post) + dx).torso_plus

    h = 1e-5
    J_fd = np.zeros((2, 6))
    for k in range(6):
        e = np.zeros(6)
        e[k] = h
        J_fd[:, k] = (psi_plus(e[:4], e[4:]) - psi_plus(-e[:4], -e[4:])) / (2 * h)
    J = np.hstack([J_s, J_x])
    assert np.allclose(J, J_fd, rtol=1e-5, atol=1e-6 * np.abs(J).max())
    # the leg state matters: a post-impact stance-leg rate error of 0.01 rad/s moves the next impact's
    # torso rate by more than 0.1 rad/s, more than the same error of the torso rate itself does (the
    # angular momentum about the stance foot; the amplification the look-ahead is there for)
    assert abs(J_s[1, 2]) * 0.01 > 0.1
    assert abs(J_s[1, 2]) > abs(J_x[1, 1])


def test_look_ahead_derivative_in_the_decision_vector(walker, default_gait, rng):
    """de/dP of the look-ahead (chain rule through the impact map's derivative d_post) = central differences
    of e over P, P including the end parameters (step angle, final leg rates)."""
    gait = default_gait
    c = RHCController(walker, gait, PROFILE)
    m = c.model
    look = LookAheadTerm(1.0, m.context.weights, m.linearization, gait.q_plus, gait.dq_plus, gait.torso_post)
    base = m.family.build(
        0.0, gait.step_time, gait.q_plus[:2], gait.dq_plus[:2], None, gait.z2_final, gait.dz2_final
    )
    torso = np.asarray(gait.torso_post) + np.array([0.01, -0.05])
    P = 0.02 * rng.standard_normal(m.family.dimension)
    e, de = look.error(m.horizon.predict(base, P, torso, True))
    h = 1e-6
    fd = np.zeros_like(de)
    for k in range(P.size):
        dP = np.zeros(P.size)
        dP[k] = h
        ep = look.error(m.horizon.predict(base, P + dP, torso, True))[0]
        em = look.error(m.horizon.predict(base, P - dP, torso, True))[0]
        fd[:, k] = (ep - em) / (2 * h)
    assert np.allclose(de, fd, rtol=1e-4, atol=1e-5 * np.abs(de).max())
    assert np.abs(e).max() > 1e-3  # off the orbit: the term is not trivially zero


def _walk(walker, gait, settings, steps, push=None):
    ctrl = RHCController(walker, gait, settings)
    jumps = () if push is None else (push.jump(walker),)
    res = simulate(walker, ctrl, gait.q_plus, gait.dq_plus, steps, SimulationOptions(jumps=jumps))
    return ctrl, res


def test_options_leave_the_designed_orbit_unchanged(walker, default_gait):
    """On the orbit the plan is P = 0 (zero torso error, zero look-ahead error): the same walk as the
    default, to the orbit's requirement 1e-6 (the default itself stays within 1e-8)."""
    gait = default_gait
    base, r0 = _walk(walker, gait, RHCSettings(), 3)
    ctrl, r1 = _walk(walker, gait, PROFILE, 3)
    assert r0.ok and r1.ok
    z_star = to_section(gait.q_plus, gait.dq_plus)
    for a, b in zip(r0.steps, r1.steps, strict=True):
        assert np.abs(to_section(b.q_post, b.dq_post) - z_star).max() < 1e-6
        assert abs(a.duration - b.duration) < 1e-9
        assert np.allclose(a.max_abs_torque, b.max_abs_torque, atol=1e-3)
    n = ctrl.model.family.dimension
    assert max(np.abs(d.p[n - 3 :]).max() for d in ctrl.decisions) < 1e-6  # the step end never moves


def _check_physical(walker, res, settings):
    tr = res.trajectory
    assert np.abs(tr.u).max() <= settings.limits.u_max
    for q, dq, u in zip(tr.q, tr.dq, tr.u, strict=True):
        ddq = walker.forward_dynamics(q, dq, u)
        f = walker.contact_force_from_acceleration(q, dq, ddq)
        assert f.Fy > 0.0
        assert abs(f.Fx) <= settings.limits.mu * f.Fy


@pytest.mark.parametrize("impulse", [-3.0, 3.0])
def test_a_push_the_default_does_not_recover_is_recovered_by_foot_placement(walker, default_gait, impulse):
    """3 N s on the torso at mid-step of step 0: the default (fixed step end) fails
    (docs/disturbance-rejection.md: it recovers 1.75 N s backward and 2.0 N s forward on a 0.25 N s grid), the
    profile walks back onto
    the orbit within 1e-3 with physical contact and |u| <= 150 N m, by moving its foot."""
    gait = default_gait
    push = Push("torso", impulse, step=0, time=MID_STEP)
    z_star = to_section(gait.q_plus, gait.dq_plus)
    builder = lambda s: lambda w: RHCController(w, gait, s)  # noqa: E731
    default = run_push(walker, builder(RHCSettings()), z_star, push, steps=5)
    assert not default.recovered
    ctrl, res = _walk(walker, gait, PROFILE, 5, push)
    assert res.ok
    errors = [np.abs(to_section(r.q_post, r.dq_post) - z_star).max() for r in res.steps]
    assert errors[-1] <= 1e-3 and errors[-2] <= 1e-3
    _check_physical(walker, res, PROFILE)
    # foot placement: the pushed step ends at another step angle; backward push -> a shorter step
    nominal = res.steps[-1].step_length
    assert np.sign(res.steps[0].step_length - nominal) == np.sign(impulse)
    assert abs(res.steps[0].step_length - nominal) > 1e-3  # m


def test_torque_change_anchor_and_transition_weights(walker, default_gait, rng):
    """The torque-change term measures the change from its anchor: its rows' targets are du P_a, its merit is
    zero at P = P_a and equals the un-anchored merit of P - P_a (the term is quadratic in du P); the first
    decision of a transition step takes the transition weight, a later one the mid-step weight; the
    look-ahead takes its transition weight on a transition step."""
    from lcw.rhc import TorqueChange
    from lcw.rhc.terms import TorqueChangeTerm

    ctl = RHCController(walker, default_gait)
    ctl.start_step(0.0, default_gait.q_plus.copy(), default_gait.dq_plus.copy())
    plan = ctl.plan.prediction
    n = ctl.plan.P.shape[0]
    du = plan.sample_du
    P, anchor = rng.normal(0.0, 0.1, n), rng.normal(0.0, 0.1, n)
    plain, anchored = TorqueChangeTerm(0.3, 150.0), TorqueChangeTerm(0.3, 150.0, anchor)
    A, b, w = anchored.rows(plan, P)
    np.testing.assert_allclose(b, du.reshape(-1, n) @ anchor, rtol=1e-14, atol=0)
    assert np.all(w == plain.rows(plan, P)[2]) and np.all(plain.rows(plan, P)[1] == 0.0)
    assert anchored.merit(plan, anchor, du) == [0.0]
    assert anchored.merit(plan, P, du)[0] == pytest.approx(plain.merit(plan, P - anchor, du)[0], rel=1e-12)
    tc = TorqueChange(weight=0.1, midstep_weight=0.3, transition_weight=1e-4)
    assert (tc.at(True), tc.at(True, True), tc.at(False), tc.at(False, True)) == (0.1, 1e-4, 0.3, 0.3)
    assert TorqueChange(weight=0.1).at(True, True) == 0.1
    with pytest.raises(ControllerError, match="transition_weight"):
        TorqueChange(transition_weight=-1.0)
    look = LookAhead(weight=1.0, transition_weight=1e-3)
    assert (look.at(False), look.at(True), LookAhead().at(True)) == (1.0, 1e-3, 1.0)
    with pytest.raises(ControllerError, match="transition_weight"):
        LookAhead(transition_weight=-1.0)
