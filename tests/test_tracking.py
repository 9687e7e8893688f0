"""Input-output linearization of z2 (lcw.planning.tracking): torques produce the commanded leg
accelerations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from lcw import FunctionController, SimulationOptions, simulate
from lcw.analysis.disturbances import Push
from lcw.analysis.recovery import run_push
from lcw.analysis.section import from_section
from lcw.controllers import DEFAULT_CONTROLLER, controller
from lcw.errors import ControllerError, ModelError
from lcw.model import PhysicalLimits
from lcw.planning.reference import ReferenceFamily
from lcw.planning.tracking import Tracker, TrackingLaw, TrackingLimits, TrackingSettings


def test_torque_produces_the_commanded_leg_acceleration(walker, rng):
    tracker = Tracker(walker, TrackingSettings(frequency=20.0, damping=0.8))
    for _ in range(10):
        q = rng.uniform(-0.5, 0.5, 3)
        dq = rng.uniform(-2, 2, 3)
        z, v, a = rng.uniform(-0.5, 0.5, 2), rng.uniform(-2, 2, 2), rng.uniform(-10, 10, 2)
        u = tracker.torque(q, dq, z, v, a)
        ddq = walker.forward_dynamics(q, dq, u)
        g = tracker.gains
        want = a + g.kd * (v - dq[:2]) + g.kp * (z - q[:2])
        np.testing.assert_allclose(ddq[:2], want, atol=1e-7)


def test_a_reference_from_the_present_state_is_tracked_exactly(walker, default_gait):
    g = default_gait
    ref = ReferenceFamily().build(
        0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
    )
    tracker = Tracker(walker)
    ctl = FunctionController(lambda t, q, dq: tracker.torque(q, dq, *ref.evaluate(t)))
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 1, SimulationOptions())
    assert res.ok
    traj = res.trajectory
    err = max(np.max(np.abs(traj.q[i, :2] - ref.evaluate(t)[0])) for i, t in enumerate(traj.t))
    assert err < 1e-7
    assert res.steps[0].duration == pytest.approx(g.step_time, abs=1e-7)


def test_gains_are_validated():
    with pytest.raises(ControllerError, match="frequency"):
        TrackingSettings(frequency=0.0)
    with pytest.raises(ControllerError, match="damping"):
        TrackingSettings(damping=-1.0)


# ---------------------------------------------------------------------- contact- and torque-aware feedback
def _limited(walker, u_max=150.0, mu=0.8, **margins):
    return Tracker(walker, TrackingSettings(limits=TrackingLimits(**margins)), PhysicalLimits(u_max, mu))


def test_affine_stance_solution_matches_the_models_forward_dynamics_and_contact_force(walker, rng):
    tracker = _limited(walker)
    for _ in range(10):
        q = rng.uniform(-0.5, 0.5, 3)
        dq = rng.uniform(-2, 2, 3)
        v = rng.uniform(-20, 20, 2)
        aff = tracker.affine(q, dq)
        u = aff.u0 + aff.U @ v
        # the torques produce v on the legs and c0 + c.v on the torso (ABA of the plant)...
        ddq = walker.forward_dynamics(q, dq, u)
        np.testing.assert_allclose(ddq[:2], v, atol=1e-8)
        assert ddq[2] == pytest.approx(aff.c0 + aff.c @ v, abs=1e-8)
        # ...and the ground reaction the model computes from that motion (RNEA of the extended model)
        f = walker.contact_force_from_acceleration(q, dq, ddq)
        np.testing.assert_allclose(aff.f0 + aff.Fv @ v, [f.Fx, f.Fy], atol=1e-7)


def _post_jump_states(walker, default_gait, rng, n):
    """States of the default orbit with a random velocity jump on the legs (a push), and the reference
    that was in force (the pre-jump state's): the PD feedback is large."""
    g = default_gait
    ref = ReferenceFamily().build(
        0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
    )
    out = []
    for _ in range(n):
        t = rng.uniform(0.05, 0.7)
        z, v, a = ref.evaluate(t)
        q = np.array([z[0], z[1], g.torso_post[0] - 0.4 * t])
        dq = np.array([v[0], v[1], g.torso_post[1] - 2.0 * t])
        dq[:2] += rng.uniform(-2.0, 2.0, 2)
        out.append((q, dq, z, v, a))
    return out


def test_limited_feedback_keeps_the_simulated_contact_force_in_the_cone(walker, default_gait, rng):
    lim = dict(u_max=150.0, mu=0.8, friction_margin=0.05, min_normal_force=20.0)
    tracker = _limited(walker, **lim)
    plain = Tracker(walker)
    mu = lim["mu"] - lim["friction_margin"]
    scaled = 0
    for q, dq, z, v, a in _post_jump_states(walker, default_gait, rng, 60):
        # the feedforward alone is inside the limits at these states (checked, not assumed)
        u_ff = plain.solve(q, dq, a)[0]
        f_ff = walker.stance_force(q, dq, u_ff)
        if not (np.max(np.abs(u_ff)) < 150 and f_ff.Fy > 20 and abs(f_ff.Fx) < mu * f_ff.Fy):
            continue
        u = tracker.torque(q, dq, z, v, a)
        f = walker.stance_force(q, dq, u)  # independent: ABA, then the extended model's RNEA
        assert np.max(np.abs(u)) <= 150.0 + 1e-6
        assert f.Fy >= 20.0 - 1e-6
        assert abs(f.Fx) <= mu * f.Fy + 1e-6
        lam = tracker.last_scale
        if lam < 1.0:
            scaled += 1
            # the scale is the largest one: one limit is active at the commanded acceleration
            slack = min(150 - abs(u[0]), 150 - abs(u[1]), f.Fy - 20.0, mu * f.Fy - abs(f.Fx))
            assert slack == pytest.approx(0.0, abs=1e-6)
            # and the legs get the feedforward plus that fraction of the PD command
            ddq = walker.forward_dynamics(q, dq, u)
            want = a + lam * (plain.commanded_acceleration(q, dq, z, v, a) - a)
            np.testing.assert_allclose(ddq[:2], want, atol=1e-7)
        else:
            np.testing.assert_allclose(u, plain.torque(q, dq, z, v, a), atol=1e-9)
    assert scaled >= 5  # the test exercised the limits (with plain PD these jumps leave the cone)


def test_limited_feedback_is_continuous_in_the_state(walker, default_gait, rng):
    """No switching: along a line of states through the limit, the torque changes by O(step)."""
    tracker = _limited(walker)
    q, dq, z, v, a = _post_jump_states(walker, default_gait, rng, 1)[0]
    direction = np.array([0.0, 0.0, 0.0, 1.0, -1.0, 0.0])
    hs = np.linspace(-3.0, 3.0, 3001)
    us, lams = [], []
    for h in hs:
        x = np.concatenate([q, dq]) + h * direction
        us.append(tracker.torque(x[:3], x[3:], z, v, a))
        lams.append(tracker.last_scale)
    us = np.array(us)
    jumps = np.max(np.abs(np.diff(us, axis=0)), axis=1) / (hs[1] - hs[0])
    assert min(lams) < 1.0 and max(lams) == 1.0  # the line crosses the limit
    assert np.max(jumps) < 5e3  # N m per rad/s: Lipschitz (a jump would be ~1e5-1e6 here)


def test_limits_are_validated(walker):
    with pytest.raises(ControllerError, match="friction_margin"):
        TrackingLimits(friction_margin=-0.1)
    with pytest.raises(ControllerError, match="friction_margin 0.9 must be below mu = 0.8"):
        Tracker(walker, TrackingSettings(limits=TrackingLimits(friction_margin=0.9)))
    with pytest.raises(ModelError, match="u_max"):
        PhysicalLimits(u_max=0.0)
    with pytest.raises(ControllerError, match="min_normal_force"):
        TrackingLimits(min_normal_force=-1.0)
    with pytest.raises(ControllerError, match="TrackingLimits"):
        TrackingSettings(limits=(150.0, 0.8))
    with pytest.raises(ControllerError, match="projection must be True or False"):
        TrackingLimits(projection="yes")


def test_a_feedforward_beyond_the_torque_bound_saturates(walker, default_gait, rng):
    """Without the projection, where the reference's own acceleration asks more than u_max of a hip, the
    limited tracker gives that hip exactly +-u_max (as a saturated actuator), and a hip within the bound the
    torque of the scaled command (eq. 1 solved for it by RNEA)."""
    tracker = _limited(walker, projection=False)
    plain = Tracker(walker)
    saturated = 0
    for q, dq, z, v, a in _post_jump_states(walker, default_gait, rng, 30):
        a = a + rng.normal(0.0, 150.0, 2)  # rad/s^2: a reference the hips cannot follow within 150 N m
        u = tracker.torque(q, dq, z, v, a)
        lam = tracker.last_scale
        aff = tracker.affine(q, dq)
        g = tracker.gains
        d = g.kd * (v - dq[:2]) + g.kp * (z - q[:2])
        u_cmd = aff.u0 + aff.U @ (a + lam * d)  # the scaled command, unsaturated
        np.testing.assert_allclose(u_cmd, plain.solve(q, dq, a + lam * d)[0], atol=1e-8)
        assert np.all(np.abs(u) <= 150.0)
        for j in range(2):
            if abs(u_cmd[j]) > 150.0:
                saturated += 1
                assert u[j] == math.copysign(150.0, u_cmd[j])
            else:
                assert u[j] == pytest.approx(u_cmd[j], abs=1e-9)
    assert saturated >= 10  # the test exercised the saturation


def test_a_command_outside_the_contacts_limits_is_projected_onto_them(walker, default_gait, rng):
    """With the projection, where the reference's own acceleration asks for a stance reaction outside the
    friction cone (or beyond u_max, or below F_min), the torque applied keeps the simulated reaction within
    (mu - margin) F_y and F_y >= F_min, and |u| <= u_max, whenever some torque of the box does; else the
    torque stays within the box. The reaction is the plant's (ABA, then the extended model's RNEA), and
    whether the limits can be met at all is decided by an LP on that reaction, affine in u."""
    tracker = _limited(walker)
    plain = Tracker(walker)
    mu = 0.8 - 0.05
    held = empty = 0
    for q, dq, z, v, a in _post_jump_states(walker, default_gait, rng, 40):
        a = a + rng.normal(0.0, 150.0, 2)  # rad/s^2: a reference outside the limits
        forces = [walker.stance_force(q, dq, w) for w in (np.zeros(2), np.eye(2)[0], np.eye(2)[1])]
        F0 = np.array([forces[0].Fx, forces[0].Fy])
        A = np.array([[f.Fx, f.Fy] for f in forces[1:]]).T - F0[:, None]
        rows = np.array([-A[1], A[0] - mu * A[1], -A[0] - mu * A[1]])
        bound = np.array([F0[1] - 20.0, mu * F0[1] - F0[0], mu * F0[1] + F0[0]])
        lp = linprog(np.zeros(2), A_ub=rows, b_ub=bound, bounds=[(-150.0, 150.0)] * 2, method="highs")
        u = tracker.torque(q, dq, z, v, a)
        f = walker.stance_force(q, dq, u)
        assert np.max(np.abs(u)) <= 150.0
        d = tracker.gains.kd * (v - dq[:2]) + tracker.gains.kp * (z - q[:2])
        u_cmd = plain.solve(q, dq, a + tracker.last_scale * d)[0]  # the command: feedforward, scaled feedback
        f_cmd = walker.stance_force(q, dq, u_cmd)
        outside = abs(f_cmd.Fx) > mu * f_cmd.Fy or f_cmd.Fy < 20.0 or np.max(np.abs(u_cmd)) > 150.0
        if lp.status == 0:  # some torque of the box keeps the contact
            assert f.Fy >= 20.0 - 1e-6 and abs(f.Fx) <= mu * f.Fy + 1e-6
            held += outside
        else:
            empty += 1
    assert held >= 10, (held, empty)  # the projection was exercised


def test_after_a_late_push_the_projection_holds_the_stance_reaction_within_the_margin(walker):
    """-11 N s on the torso at 0.7 s of step 0: the default's command asks for a stance reaction beyond
    (mu - margin) F_y in step 0 (|F_t/F_n| 0.76 with the torque only clipped); the contact-feasible torque
    holds it at 0.75, and the default walks on with every step's friction ratio within mu - margin (the
    plant's reaction, on the full simulator)."""
    import dataclasses

    from lcw.controllers.registry import rhc_controller
    from lcw.rhc import RHCSettings

    spec = controller(DEFAULT_CONTROLLER, walker)
    q0, dq0 = from_section(spec.orbit(walker).z)
    jump = Push("torso", -11.0, step=0, time=0.7).jump(walker)
    base = RHCSettings.recommended()
    ratios = {}
    for projection in (False, True):
        tracking = dataclasses.replace(base.tracking, limits=TrackingLimits(projection=projection))
        settings = dataclasses.replace(base, tracking=tracking)
        ctl = rhc_controller(settings, walker, gait=spec.gait).build(walker)
        res = simulate(walker, ctl, q0, dq0, 3, SimulationOptions(jumps=(jump,)))
        assert res.ok, res.message
        ratios[projection] = [s.max_friction_ratio for s in res.steps]
    margin = base.limits.mu - TrackingLimits().friction_margin
    assert ratios[False][0] > margin + 1e-3  # the clipped command leaves the margin (within mu: it walks)
    assert max(ratios[True]) <= margin + 1e-9  # the projected one does not


def test_a_late_backward_push_is_walked_within_the_bound(walker):
    """-4.5 N s on the hip at 0.65 s of step 1: the plan kept after the next step's failed decisions asks up
    to 161 N m of the tracking; saturated at 150 N m, the default walks back onto its orbit (every step
    physical on the full simulator)."""
    spec = controller(DEFAULT_CONTROLLER, walker)
    push = Push("hip", -4.5, step=1, time=0.65)
    out = run_push(walker, spec.build, spec.orbit(walker).z, push, steps=30, tol=1e-3)
    assert out.recovered and out.status == "walking", out.message
    assert out.peak_torque == pytest.approx(150.0, rel=1e-12)  # the bound was reached, and held


@pytest.mark.parametrize("fade", [0.0, 0.01, 0.05, math.inf])
def test_past_its_end_the_reference_goes_on_as_its_integrals_say(walker, default_gait, fade):
    """Past the planned impact the law's reference is the end state continued with the end acceleration
    faded (TrackingSettings.end_fade): its angle and rate are the integrals of its rate and acceleration
    (central differences), the acceleration is continuous at the end for a fade > 0 and vanishes for
    0, and a fade of inf keeps the end acceleration."""
    g = default_gait
    ref = ReferenceFamily().build(
        0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final
    )
    law = TrackingLaw(ref, TrackingSettings(end_fade=fade), PhysicalLimits(), Tracker(walker), None)
    t_end = ref.t_end
    _, _, a_end = ref.evaluate(t_end)
    assert np.max(np.abs(a_end)) > 1.0  # rad/s^2: a continuation that holds the velocity at once jumps
    z, v, a = law.reference_state(t_end + 1e-9)
    if fade > 0.0:
        np.testing.assert_allclose(a, a_end, rtol=1e-5)
    else:
        np.testing.assert_array_equal(a, 0.0)
    h = 1e-5
    for dt in (1e-3, 0.01, 0.03, 0.1):
        t = t_end + dt
        zm, vm, _ = law.reference_state(t - h)
        zp, vp, _ = law.reference_state(t + h)
        z, v, a = law.reference_state(t)
        np.testing.assert_allclose((zp - zm) / (2 * h), v, atol=1e-8)
        np.testing.assert_allclose((vp - vm) / (2 * h), a, atol=1e-6)
        if math.isinf(fade):  # the end acceleration kept
            z_e, v_e, _ = ref.evaluate(t_end)
            np.testing.assert_allclose(z, z_e + v_e * dt + 0.5 * a_end * dt**2, atol=1e-12)
            np.testing.assert_allclose(a, a_end, atol=1e-12)


def test_the_end_fade_is_checked():
    with pytest.raises(ControllerError, match="end_fade"):
        TrackingSettings(end_fade=-0.01)
    with pytest.raises(ControllerError, match="end_fade"):
        TrackingSettings(end_fade=math.nan)
