"""The two-step horizon (lcw.planning.horizon): chain rule through the first impact against finite
differences."""

from __future__ import annotations

import numpy as np
import pytest

from lcw import simulate
from lcw.planning.horizon import HorizonPredictor
from lcw.planning.prediction import PredictorSettings, make_predictor
from lcw.planning.reference import ReferenceFamily
from lcw.rhc import FreeStepEnd, RHCController, RHCSettings, TwoStepHorizon


@pytest.fixture(scope="module")
def setup(walker, default_gait):
    g = default_gait
    family = ReferenceFamily(bump_joints=(0, 1), end_parameters=True)
    predictor = make_predictor(walker, PredictorSettings(max_step=0.005))
    hp = HorizonPredictor(predictor, family, 2, g.z2_final, g.dz2_final, g.step_time)
    base = family.build(0.0, g.step_time, g.q_plus[:2], g.dq_plus[:2], None, g.z2_final, g.dz2_final)
    return g, hp, base


@pytest.mark.parametrize("delta", [0.0, 0.5])
def test_two_step_jacobians_match_finite_differences(setup, delta, rng):
    """delta != 0: a disturbance torque (N m) on the unactuated row in both steps."""
    g, hp, base = setup
    P = rng.normal(0.0, 0.02, hp.dimension)
    torso = np.array([g.q_plus[2] + 0.005, g.dq_plus[2] - 0.02])
    plan = hp.predict(base, P, torso, first=True, disturbance=delta)
    assert not plan.fell and plan.torso_plus.shape == (2, 2)
    h = 1e-6
    for j in range(hp.dimension):
        dP = np.zeros(hp.dimension)
        dP[j] = h
        plus = hp.predict(base, P + dP, torso, first=True, disturbance=delta)
        minus = hp.predict(base, P - dP, torso, first=True, disturbance=delta)
        np.testing.assert_allclose(
            plan.jacobians[:, :, j], (plus.torso_plus - minus.torso_plus) / (2 * h), rtol=1e-5, atol=1e-6
        )
        np.testing.assert_allclose(
            plan.sample_du[:, :, j], (plus.sample_u - minus.sample_u) / (2 * h), rtol=1e-5, atol=1e-4
        )
        np.testing.assert_allclose(
            plan.sample_dz2[:, :, j], (plus.sample_q[:, :2] - minus.sample_q[:, :2]) / (2 * h), atol=1e-7
        )
        assert plan.d_end_rate[j] == pytest.approx((plus.end_rate - minus.end_rate) / (2 * h), abs=1e-6)


def test_the_second_step_starts_where_the_first_impact_puts_the_walker(setup):
    g, hp, base = setup
    P = np.zeros(hp.dimension)
    P[4:7] = (0.01, 0.1, -0.05)  # end parameters of the present step
    plan = hp.predict(base, P, np.array([g.q_plus[2], g.dq_plus[2]]), first=True)
    one, two = plan.steps
    z, v, _ = plan.references[1].evaluate(plan.references[1].t0)
    np.testing.assert_allclose(z, one.impact.q_plus[:2], atol=1e-12)
    np.testing.assert_allclose(v, one.impact.dq_plus[:2], atol=1e-12)
    assert one.q_minus[0] == pytest.approx(g.z2_final[0] + 0.01, abs=1e-12)
    # the second step ends on the nominal S2^f
    np.testing.assert_allclose(two.q_minus[:2], g.z2_final, atol=1e-12)
    np.testing.assert_allclose(two.dq_minus[:2], g.dz2_final, atol=1e-10)


def test_the_disturbance_acts_in_both_steps_of_the_horizon(setup, walker):
    """Each step of a 2-step horizon under delta (N m) is the one-step prediction under delta from where
    the horizon says the step starts, and at every sample of both steps the planned motion has
    ``M ddq + N + G = S u + (0, 0, delta)`` (the model's inverse dynamics): u = rows 0-1 and
    ``a^T (M ddq + N + G) = delta``."""
    g, hp, base = setup
    delta = 0.5  # N m
    P = np.zeros(hp.dimension)
    torso = np.array([g.q_plus[2], g.dq_plus[2]])
    plan = hp.predict(base, P, torso, first=True, disturbance=delta)
    free = hp.predict(base, P, torso, first=True)
    assert not plan.fell and not free.fell
    one, two = plan.steps
    pr = hp.predictor
    again = pr.predict(
        plan.references[1],
        np.array([one.impact.q_plus[2], one.impact.dq_plus[2]]),
        include_start=True,
        disturbance=delta,
    )
    np.testing.assert_allclose(two.torso_plus, again.torso_plus, atol=1e-12)
    assert np.all(np.abs(plan.torso_plus - free.torso_plus) > 1e-3)  # both impacts move
    for st in plan.steps:
        for q, dq, ddq, u in zip(st.sample_q, st.sample_dq, st.sample_ddq, st.sample_u, strict=True):
            tau = walker.inverse_dynamics(q, dq, ddq)  # M ddq + N + G (N m)
            np.testing.assert_allclose(tau[:2], u, atol=1e-8)
            assert tau.sum() == pytest.approx(delta, abs=1e-8)


@pytest.mark.parametrize(("horizon_steps", "steps"), [(1, 2), (2, 0), (2, 3)])
def test_steps_beyond_the_horizon_are_refused(setup, horizon_steps, steps):
    g, hp, base = setup
    horizon = HorizonPredictor(hp.predictor, hp.family, horizon_steps, g.z2_final, g.dz2_final, g.step_time)
    torso = np.array([g.q_plus[2], g.dq_plus[2]])
    with pytest.raises(ValueError, match=f"steps must be 1 to the horizon's {horizon_steps}, got {steps}"):
        horizon.predict(base, np.zeros(horizon.dimension), torso, first=True, steps=steps)


def test_two_step_controller_stays_on_the_orbit(walker, default_gait):
    g = default_gait
    settings = RHCSettings(horizon=TwoStepHorizon(), step_end=FreeStepEnd())
    ctl = RHCController(walker, g, settings)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 2)
    assert res.ok, res.message
    for s in res.steps:
        assert abs(s.q_post[2] - g.torso_post[0]) < 1e-6 and abs(s.dq_post[2] - g.torso_post[1]) < 1e-6
