"""lcw.baselines.hzd: the Grizzle-Abba-Plestan (2001) controller zeroes its outputs in finite time and walks
on a physical periodic orbit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import lcw
from lcw.analysis.poincare import from_section, run_from_section, to_section
from lcw.baselines.hzd import HZDGains, bhat_bernstein, build_hzd
from lcw.errors import ControllerError


@pytest.fixture(scope="module")
def orbit(hzd_orbit):
    return hzd_orbit


def test_bhat_bernstein_settles_a_double_integrator_in_finite_time():
    # ddy = v(y, dy): the time to divide |y| by 100 shrinks decade after decade (an exponential law
    # takes equal times), and y reaches 1e-10 in bounded time.
    a, eps = 0.9, 0.1

    def rhs(t, x):
        return [x[1], bhat_bernstein(x[0], x[1], a, eps)]

    t = np.linspace(0.0, 2.0, 20001)
    sol = solve_ivp(rhs, (0.0, 2.0), [0.3, -1.0], t_eval=t, rtol=1e-12, atol=1e-14, method="DOP853")
    y = np.abs(sol.y[0])

    def last_above(level):
        return t[np.nonzero(y > level)[0][-1]]

    t2, t4, t6 = last_above(1e-2), last_above(1e-4), last_above(1e-6)
    assert t6 - t4 < 0.7 * (t4 - t2)
    assert last_above(1e-10) < 1.5
    assert np.all(y[t > 1.5] < 1e-10)


def test_orbit_is_the_2001_orbit(orbit):
    # The published numbers of the 2001 controller on this walker (Grizzle, Abba & Plestan 2001): a step of
    # 0.828 s at 0.9245 m/s, dominant multiplier 0.555, peak torque about 149 N m.
    assert orbit.period == pytest.approx(0.828, rel=5e-3)
    assert orbit.speed == pytest.approx(0.9245, rel=1e-2)
    assert orbit.dominant == pytest.approx(0.555, abs=1e-2)
    assert orbit.peak_torque.max() == pytest.approx(149.0, abs=1.0)


def test_input_output_linearization_gives_the_double_integrator(walker, rng):
    # With u from the controller, the plant's true ddy (H ddq + dH/dt dq, by finite differences of
    # dy along the flow) equals v of the stabilizer, for random states.
    c = build_hzd(walker)
    g = c.gains
    for _ in range(20):
        q = rng.uniform(-0.4, 0.4, 3)
        dq = rng.uniform(-2.0, 2.0, 3)
        u = c.torque(0.0, q, dq)
        ddq = walker.forward_dynamics(q, dq, u)
        y, dy = c.law(0.0).outputs(q, dq)
        v = np.array([bhat_bernstein(y[i], dy[i], g.alpha, g.epsilon) for i in range(2)])
        h = 1e-6
        dy_p = c.law(0.0).outputs(q + h * dq + 0.5 * h**2 * ddq, dq + h * ddq)[1]
        dy_m = c.law(0.0).outputs(q - h * dq + 0.5 * h**2 * ddq, dq - h * ddq)[1]
        np.testing.assert_allclose((dy_p - dy_m) / (2 * h), v, rtol=1e-5, atol=1e-4)


def test_outputs_reach_zero_in_finite_time_on_the_walker(walker):
    # Constructed early-step state off the outputs: torso 0.05 rad back, swing leg 0.05 rad off,
    # both moving away from zero.
    c = build_hzd(walker)
    q0 = np.array([-0.35, 0.35 + 0.05, math.pi / 6 - 0.05])
    dq0 = np.array([1.2, -1.0, -0.3])

    def rhs(t, x):
        return np.concatenate([x[3:], walker.forward_dynamics(x[:3], x[3:], c.torque(t, x[:3], x[3:]))])

    t = np.linspace(0.0, 1.0, 5001)
    sol = solve_ivp(
        rhs, (0.0, 1.0), np.concatenate([q0, dq0]), t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853"
    )
    assert sol.success
    ys = np.array([np.concatenate(c.law(0.0).outputs(x[:3], x[3:])) for x in sol.y.T])
    err = np.abs(ys).max(axis=1)
    assert err[0] >= 0.05

    def last_above(level):
        return t[np.nonzero(err > level)[0][-1]]

    # (below ~1e-8 the integrator's own error, tolerance 1e-11, takes over)
    settled = last_above(1e-7)
    assert settled < 0.8, f"outputs still off by > 1e-7 at {settled:.3f} s"
    assert np.all(err[t > 0.8] < 1e-7)
    # finite time, not exponential: each decade of the error takes less time than the one before
    # (an exponential law takes equal times), and the times shrink geometrically
    decades = np.diff([last_above(10.0**-k) for k in range(2, 8)])
    assert np.all(np.diff(decades) < 0.0), decades
    assert decades[-1] < 0.5 * decades[0], decades


def test_orbit_is_periodic_and_impacts_where_designed(walker, orbit):
    res = run_from_section(walker, lambda: build_hzd(walker), orbit.z, 6)
    assert res.ok, res.message
    th = math.pi / 8
    for rec in res.steps:
        np.testing.assert_allclose(to_section(rec.q_post, rec.dq_post), orbit.z, atol=1e-7)
        assert rec.duration == pytest.approx(orbit.period, abs=1e-7)
        # the switch is at q1 = theta, q2 = -theta, torso at pi/6: the swing foot is on the ground there (to
        # far below the guard's tolerance), landing tangentially (on y2 = 0 its vertical speed is 0)
        np.testing.assert_allclose(rec.q_pre, [th, -th, math.pi / 6], atol=1e-8)
        assert (
            abs(lcw.sim.swing_foot_height(rec.q_pre, walker.params.r))
            < 1e-3 * build_hzd(walker).guard.tolerance
        )
        assert abs(rec.dq_pre[0] + rec.dq_pre[1]) < 1e-7
    assert orbit.speed == pytest.approx(orbit.step_length / orbit.period)
    assert orbit.step_length == pytest.approx(2 * math.sin(th), abs=1e-8)


def test_orbit_is_physical(walker, orbit):
    # Contact forces and torques along the orbit; the 2001 controller peaks at about 149 N m.
    assert orbit.min_normal_force > 0.0
    assert orbit.max_friction_ratio < 0.8
    assert 140.0 < orbit.peak_torque.max() < 150.0
    q, dq = from_section(orbit.z)
    res = run_from_section(
        walker, lambda: build_hzd(walker), orbit.z, 1, lcw.SimulationOptions(sample_dt=2e-4)
    )
    rec = res.steps[0]
    imp = res.impacts[0]
    assert imp.impulse[1] > 0.0 and imp.friction_ratio < 0.8 and imp.lifts_off
    # Energy balance on the cycle: the work of the hip torques over the step (power u . S^T dq)
    # equals the kinetic energy the impact removes.
    tr = res.trajectory
    power = np.einsum("ij,ij->i", tr.u, tr.dq @ walker.input_matrix())
    work = np.trapezoid(power, tr.t)
    impact_loss = walker.energy(rec.q_pre, rec.dq_pre) - walker.energy(rec.q_post, rec.dq_post)
    assert impact_loss > 0.0
    assert work == pytest.approx(impact_loss, rel=2e-3)
    assert walker.energy(q, dq) == pytest.approx(walker.energy(rec.q_post, rec.dq_post), abs=1e-7)


def test_dominant_multiplier_is_the_decay_rate_of_errors(walker, orbit):
    # Independent of the finite-difference Jacobian: a small perturbation decays by |lambda_max|
    # per step once the deadbeat directions have died out.
    assert orbit.stable
    z0 = orbit.z + np.array([0.0, 0.0, 0.01, 0.0, 0.0])
    res = run_from_section(walker, lambda: build_hzd(walker), z0, 5)
    assert res.ok, res.message
    errs = [np.abs(to_section(r.q_post, r.dq_post) - orbit.z).max() for r in res.steps]
    ratios = np.array(errs[2:]) / np.array(errs[1:-1])
    np.testing.assert_allclose(ratios, orbit.dominant, rtol=0.05)
    # the other multipliers are those of the finite-time (deadbeat) output convergence
    assert np.all(np.abs(orbit.multipliers[1:]) < 1e-3)


@pytest.mark.parametrize(
    ("case", "q", "dq"),
    [
        # q1 reaches theta 0.006 rad short of the mirror image (the foot ~2 mm up): the step ends later, when
        # the stabilizer has brought the foot down to the tolerance
        ("late", [math.pi / 8 - 0.01, -(math.pi / 8 - 0.01) - 0.006, math.pi / 6], [1.6, -1.6, 0.0]),
        # the swing leg swung down at 5 rad/s relative to the mirror image: the foot goes below the ground's
        # level ahead of the stance foot before q1 = theta, the early touchdown
        ("early", [0.1, -0.11, math.pi / 6], [1.5, 3.5, 0.0]),
    ],
)
def test_switch_off_the_zero_dynamics(walker, case, q, dq):
    tol = build_hzd(walker).guard.tolerance
    ends = {}
    for integrator in ("scipy", "compiled"):
        res = lcw.simulate(
            walker,
            build_hzd(walker),
            q,
            dq,
            1,
            lcw.SimulationOptions(integrator=integrator, check_contact=False),
        )
        assert res.ok, res.message
        rec = res.steps[0]
        height = lcw.sim.swing_foot_height(rec.q_pre, walker.params.r)
        if case == "late":
            assert rec.q_pre[0] > math.pi / 8 and height == pytest.approx(tol, abs=1e-12)
        else:
            assert 0.0 < rec.q_pre[0] < math.pi / 8 and height == pytest.approx(-tol, abs=1e-12)
        ends[integrator] = rec
    assert ends["scipy"].duration == pytest.approx(ends["compiled"].duration, abs=1e-8)
    np.testing.assert_allclose(ends["scipy"].q_pre, ends["compiled"].q_pre, atol=1e-7)


def test_bad_gains_are_rejected(walker):
    with pytest.raises(ControllerError, match="alpha"):
        HZDGains(alpha=1.2)
    with pytest.raises(ControllerError, match="epsilon"):
        HZDGains(epsilon=0.0)
    with pytest.raises(ControllerError, match="touchdown_tolerance"):
        HZDGains(touchdown_tolerance=-1e-3)
    with pytest.raises(ControllerError, match="unknown HZD gain"):
        build_hzd(walker, alfa=0.9)
