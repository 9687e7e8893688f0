"""lcw.baselines.hzd on the compiled integrator (the HZDLaw's kernel arguments, lcw.kernels.laws): the
compiled law against the Python controller on Pinocchio, the input-output linearization it must achieve, and
closed-loop walks against the SciPy path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_same_run

from lcw.analysis.poincare import StepMap, from_section, jacobian, multipliers, to_section
from lcw.baselines.hzd import HZDController, HZDGains, HZDLaw, bhat_bernstein
from lcw.errors import ControllerError
from lcw.kernels.laws import closed_loop
from lcw.model.point_mass import point_mass_model
from lcw.model.variants import sloped_walker, walker_with
from lcw.sim import SimulationOptions, simulate

# Both paths hold the local error of every step below 1e-10 (atol + rtol |x|), DOP853 at
# rtol = atol = 1e-10 and 5(4) at HZD_ACCURACY_FACTOR times that. DOP853 takes ~140 steps per walking step, so
# its error after a step is at most ~140 x 1e-10 x (1 + |x| <= 2.5) ~ 3.5e-8 (the compiled path's bound is
# lower); the step-to-step map contracts (dominant multiplier 0.55, the others ~0), so over a walk the bound
# stays below 3.5e-8 / (1 - 0.55) ~ 8e-8. Measured against 1e-13 solutions: DOP853 off by
# 1e-10 (nominal model, 3 steps) to 2.1e-9 (controller's torso mass +20%, 3 steps) and 1.8e-8 (the 5 steps
# back from a torso perturbation of test_hzd_walk_agrees_with_scipy, in dq3 just before the switch, where the
# torso's output sits at the stabilizer's Hoelder point), the compiled path by <= 2.2e-10. The tolerance sits
# between.
IMPACT_TOL = 5e-8  # rad, rad/s, s
# The SciPy path's samples come from DOP853's dense output, the compiled ones are step ends. Once the outputs
# have reached zero the closed loop sits on the stabilizer's Hoelder points (y = dy = 0), where its
# derivatives are unbounded and DOP853's interpolant between step ends is poor: measured against
# 1e-13 solutions in the walks of these tests, the dense output is off by up to 5.3e-7 rad/s in dq and
# 2.2e-5 N m in u, the compiled samples by <= 2.2e-9 rad/s and 6.8e-7 N m. The torques inherit the state's
# error through the stabilizer's gain (its derivative in dy grows like |eps dy|^(alpha - 1) near dy = 0) and
# the decoupling matrix.
SAMPLE_TOL = 1e-6  # rad, rad/s
EFFORT_TOL = 1e-4  # N m, N


@pytest.fixture(scope="module")
def heavy_torso(walker, tmp_path_factory):
    """A controller model with the torso mass off by +20% (as in the disturbance tests)."""
    params = walker.params.replace(MT=walker.params.MT * 1.2)
    return walker_with(params, str(tmp_path_factory.mktemp("heavy")))


@pytest.fixture(scope="module")
def orbit(hzd_orbit):
    return hzd_orbit


def _random_state(rng, ctrl: HZDController, kind: int) -> np.ndarray:
    """kind 0: anywhere; 1: on the outputs' zero (y = 0, dy = 0); 2: within 1e-9 of it (the stabilizer's
    Hoelder points); 3: y off, dy = 0 (x2 = 0 exactly)."""
    q = rng.uniform(-0.5, 0.5, 3)
    dq = rng.uniform(-2.0, 2.0, 3)
    if kind:
        g = ctrl.gains
        small = 1e-9 if kind == 2 else 0.0
        q[2] = g.torso_angle + small * rng.uniform(-1, 1)
        q[1] = -q[0] + small * rng.uniform(-1, 1)
        if kind == 3:
            q[1:] += rng.uniform(-0.05, 0.05, 2)
        dq[2] = small * rng.uniform(-1, 1)
        dq[1] = -dq[0] + small * rng.uniform(-1, 1)
    return np.concatenate([q, dq])


def test_compiled_torque_is_the_controllers_torque(walker, heavy_torso, rng):
    # HZDController.torque (Pinocchio M and N + G, numpy solves) against the compiled law (point-mass rows,
    # adjugate, Cramer), for the nominal and a wrong controller model, with and without a torque limit; ddq
    # and the stance reaction against the plant's Pinocchio model. The point-mass model reproduces Pinocchio's
    # M to ~2e-12 kg m^2 (the URDF's rounding), so agreement to ~1e-11 relative is all there is to expect.
    plant, _ = point_mass_model(walker)
    P = plant.args
    seen_limited = 0
    for ctrl_walker in (walker, heavy_torso):
        for gains in (HZDGains(), HZDGains(torque_limit=60.0, torso_angle=0.4)):
            ctrl = HZDController(ctrl_walker, gains)
            law = ctrl.law(0.0)
            assert isinstance(law, HZDLaw)
            C, L = law.kernel_args()
            for i in range(24):
                x = _random_state(rng, ctrl, i % 4)
                t = float(rng.uniform(0.0, 1.0))  # a static feedback: t does not matter
                u = ctrl.torque(t, x[:3], x[3:])
                ddq = walker.forward_dynamics(x[:3], x[3:], u)
                f = walker.contact_force_from_acceleration(x[:3], x[3:], ddq)
                dx, u_c, f_c = closed_loop(P, C, L, t, x)
                np.testing.assert_allclose(u_c, u, rtol=1e-10, atol=1e-9)
                np.testing.assert_allclose(dx[3:], ddq, rtol=1e-10, atol=1e-9)
                np.testing.assert_array_equal(dx[:3], x[3:])
                np.testing.assert_allclose(f_c, [f.Fx, f.Fy], rtol=1e-10, atol=1e-8)
                seen_limited += gains.torque_limit is not None and bool(np.any(np.abs(u) >= 60.0))
    assert seen_limited >= 5  # the saturation was exercised


def test_compiled_law_linearizes_the_outputs(walker, rng):
    # Independent of the Python controller: with the controller's model equal to the plant, the compiled
    # closed loop's ddy = H ddq + dH/dt dq (from its own ddq) is the stabilizer's v, at random states and at
    # the Hoelder points (y = dy = 0: v = 0 exactly).
    plant, _ = point_mass_model(walker)
    P = plant.args
    ctrl = HZDController(walker)
    g = ctrl.gains
    C, L = ctrl.law(0.0).kernel_args()
    for i in range(40):
        x = _random_state(rng, ctrl, i % 4)
        q, dq = x[:3], x[3:]
        dx, _, _ = closed_loop(P, C, L, 0.0, x)
        ddq = dx[3:]
        ddy = np.array([ddq[2], ddq[0] + ddq[1]])
        y, dy = ctrl.law(0.0).outputs(q, dq)
        v = np.array([bhat_bernstein(y[k], dy[k], g.alpha, g.epsilon) for k in range(2)])
        np.testing.assert_allclose(ddy, v, rtol=1e-9, atol=1e-9)


def _compare(a, b, sample_tol: float = SAMPLE_TOL, effort_tol: float = EFFORT_TOL) -> None:
    assert_same_run(
        a,
        b,
        state_tol=IMPACT_TOL,
        effort_tol=effort_tol,
        sample_tol=sample_tol,
        time_tol=len(a.steps) * IMPACT_TOL,
        same_message=True,
    )


def _both(walker, q, dq, steps, ctrl_walker=None, gains=None):
    out = {}
    for integ in ("scipy", "compiled"):
        ctrl = HZDController(ctrl_walker or walker, gains)
        out[integ] = simulate(walker, ctrl, q, dq, steps, SimulationOptions(integrator=integ))
    a, b = out["scipy"], out["compiled"]
    assert a.stats["compiled_segments"] == 0 and b.stats["scipy_segments"] == 0
    return a, b


def test_hzd_walk_agrees_with_scipy(walker, orbit):
    # From the orbit with the torso off by (0.1 rad, 0.6 rad/s) (a corner of analyze.py's basin grid),
    # converging back: the same steps on both paths.
    q, dq = from_section(orbit.z + np.array([0.0, 0.1, 0.0, 0.0, 0.6]))
    a, b = _both(walker, q, dq, 5)
    assert a.ok and b.ok, (a.message, b.message)
    _compare(a, b)
    # auto takes the compiled path for the HZD
    c = simulate(walker, HZDController(walker), q, dq, 1)
    assert c.stats["scipy_segments"] == 0 and c.stats["compiled_segments"] == 1


def test_wrong_model_and_torque_limit_agree_with_scipy(walker, heavy_torso, orbit):
    # The controller's model with +20% torso mass and |u| <= 140 N m (the orbit's peak is ~149 N m, so the
    # limit acts every step). The saturation leaves u only Lipschitz where it sets in: measured against a
    # 1e-13 solution, DOP853's dense output is off by up to 1.6e-8 rad/s and 1.8e-6 N m in the samples of this
    # walk (the compiled samples, step ends, by 4e-11 and 2e-9), within the sample tolerances.
    q, dq = from_section(orbit.z)
    a, b = _both(walker, q, dq, 3, heavy_torso, HZDGains(torque_limit=140.0))
    assert a.ok and b.ok, (a.message, b.message)
    assert np.max(np.abs(b.trajectory.u)) == pytest.approx(140.0, abs=1e-12)
    _compare(a, b)


def test_outputs_settle_within_the_step_on_both_paths(walker, orbit):
    # Started mid-step near the zero dynamics (torso 1 mrad off, at rest relative to the outputs), the
    # outputs reach zero in finite time (~0.55 s) and stay there: the closed loop then sits on the
    # stabilizer's Hoelder points (y = dy = 0). The step control must cope (no step-size underflow), the
    # impact must be the designed one (q = (theta, -theta, pi/6), the swing foot landing tangentially on the
    # switching surface q1 = theta) and the two paths the same.
    g = HZDGains()
    ctrl = HZDController(walker, g)
    q1, dq1 = -0.3, 1.0
    q = np.array([q1, -q1, g.torso_angle + 1e-3])
    dq = np.array([dq1, -dq1, 0.0])
    a, b = _both(walker, q, dq, 1)
    assert a.ok and b.ok, (a.message, b.message)
    _compare(a, b)
    th = g.step_angle
    for res in (a, b):
        rec = res.steps[0]
        np.testing.assert_allclose(rec.q_pre, [th, -th, g.torso_angle], atol=1e-9)
        y, dy = ctrl.law(0.0).outputs(rec.q_pre, rec.dq_pre)
        # the outputs are zero at the switch to the accuracy q_pre is checked to above (they are combinations
        # of q with unit coefficients; measured 3e-11 to 3e-10, depending on the CPU's floating point), their
        # rates to the integrators' accuracy (DOP853 is off by 5e-9 rad/s here, the compiled path by 6e-11):
        # with dy2 = dq1 + dq2 = 0 the swing foot lands tangentially
        assert np.max(np.abs(y)) < 1e-9 and np.max(np.abs(dy)) < IMPACT_TOL
    ys = np.array(
        [
            np.abs(ctrl.law(0.0).outputs(qs, dqs)[0]).max()
            for qs, dqs in zip(b.trajectory.q, b.trajectory.dq, strict=True)
        ]
    )
    settled = b.trajectory.t[np.nonzero(ys > 1e-12)[0][-1]]
    assert settled < 0.8 * b.steps[0].duration  # finite time: settled well before the impact, stays settled


def test_a_slip_is_the_same_slip(walker, orbit):
    # The orbit's post-impact configuration with the torso at rest: the walker is too slow, the stance foot
    # slips; both paths must stop at the same sample with the same message.
    q, dq = from_section(orbit.z)
    dq = dq.copy()
    dq[2] = 0.0
    dq[1] = -dq[0]
    q = q.copy()
    q[2] += 1e-3
    # On the way to the slip the stance force changes fast while the outputs sit on the Hoelder points:
    # DOP853's dense output at its default tolerances is off by 1.4e-4 N in F there (4.0e-7 rad/s in dq)
    # against a 1e-13 solution, the compiled path by 5.8e-7 N. So the compiled run is compared with that
    # solution, and the default SciPy run must stop where both do, with the same message.
    a, b = _both(walker, q, dq, 1)
    assert a.status == "slipped", a.message
    ref = simulate(
        walker, HZDController(walker), q, dq, 1, SimulationOptions(integrator="scipy", rtol=1e-13, atol=1e-13)
    )
    _compare(ref, b)
    assert a.status == b.status and a.message == b.message
    assert a.trajectory.t.shape == b.trajectory.t.shape
    np.testing.assert_allclose(a.trajectory.q, b.trajectory.q, rtol=0, atol=SAMPLE_TOL)


def test_fixed_point_is_the_scipy_paths_fixed_point(walker, orbit):
    # The orbit found on the compiled path is a fixed point of the SciPy path's step map, with the same
    # period and effort, and the SciPy path's Jacobian there has the same multipliers.
    scipy_map = StepMap(walker, lambda: HZDController(walker), SimulationOptions(integrator="scipy"))
    z1, rec = scipy_map.step(orbit.z)
    np.testing.assert_allclose(z1, orbit.z, rtol=0, atol=IMPACT_TOL)
    assert rec.duration == pytest.approx(orbit.period, abs=IMPACT_TOL)
    assert np.max(rec.max_abs_torque) == pytest.approx(orbit.peak_torque.max(), abs=EFFORT_TOL)
    assert rec.min_normal_force == pytest.approx(orbit.min_normal_force, abs=EFFORT_TOL)
    assert orbit.step_length == pytest.approx(2 * walker.params.r * math.sin(math.pi / 8), abs=1e-9)
    lam = multipliers(jacobian(scipy_map, orbit.z, h=1e-5))
    # central differences with h = 1e-5 on maps accurate to ~1e-10: the Jacobians agree to ~1e-5
    assert abs(lam[0]) == pytest.approx(orbit.dominant, abs=1e-4)
    assert np.all(np.abs(lam[1:]) < 1e-3) and np.all(np.abs(orbit.multipliers[1:]) < 1e-3)
    np.testing.assert_allclose(to_section(orbit.q_post, orbit.dq_post), orbit.z, atol=0)


class NoLaw(HZDController):
    def law(self, t):
        return None


def test_no_compiled_law_means_scipy(walker, inertia_walker, orbit):
    # A controller that hands over no law, or a law with no compiled form (a torso with rotational inertia
    # is not the point-mass walker): "auto" integrates torque() by SciPy.
    q, dq = from_section(orbit.z)
    res = simulate(walker, NoLaw(walker), q, dq, 1, SimulationOptions(max_step_time=0.05))
    assert res.stats["compiled_segments"] == 0 and res.stats["scipy_segments"] == 1
    assert HZDController(inertia_walker).law(0.0).kernel_args() is None
    # a slope only tilts gravity: the sloped walker's law is compiled, with g cos and g sin in its model
    C, _ = HZDController(sloped_walker(0.05)).law(0.0).kernel_args()
    assert C[10] == pytest.approx(9.81 * math.cos(0.05)) and C[14] == pytest.approx(9.81 * math.sin(0.05))


def test_the_law_carries_the_gains(walker):
    gains = HZDGains(torso_angle=0.5, step_angle=0.4, alpha=0.9, epsilon=0.1, torque_limit=80.0)
    C, L = HZDLaw(walker, gains).kernel_args()
    assert C == point_mass_model(walker)[0].args
    assert L == (0.5, 0.9, 0.1, True, 80.0)
    assert HZDLaw(walker, HZDGains()).kernel_args()[1][3:5] == (False, 0.0)
    # the step angle is the controller's switching surface
    assert HZDController(walker, gains).guard.angle == 0.4
    for name, bad in (
        ("alpha", 1.0),
        ("epsilon", 0.0),
        ("step_angle", 2.0),
        ("torso_angle", math.nan),
        ("torque_limit", -1.0),
    ):
        with pytest.raises(ControllerError, match=name):
            HZDGains(**{name: bad})
