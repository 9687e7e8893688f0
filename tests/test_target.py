"""The orbit the RHC aims at (lcw.rhc.target): the gait's periodic orbit on the believed model.

Checks: followed onto a slope or another torso mass, the orbit is the plant's own periodic orbit of the same
gait (the one lcw.gait.design_gait designs on the plant's walker, itself verified by a full simulation), also
when the belief jumps far (continuation); on the plant's own model the retargeted controller walks that orbit
with plans p -> 0; the settings are range-checked."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw import simulate
from lcw.analysis.poincare import to_section
from lcw.config import with_overrides
from lcw.errors import ControllerError
from lcw.gait import design_gait
from lcw.model.variants import sloped_walker
from lcw.rhc import BeliefOrbit, ModelEstimator, RHCController, RHCSettings
from lcw.rhc.estimation import believed_predictor
from lcw.rhc.target import AimedOrbit

ESTIMATE = RHCSettings(estimators=(ModelEstimator(),), target=BeliefOrbit())


def _belief(ctl: RHCController, slope: float, mass: float):
    return dataclasses.replace(
        ctl.belief,
        slope=slope,
        torso_mass=mass,
        predictor=believed_predictor(ctl.model.context, slope, mass),
    )


@pytest.mark.parametrize(
    "degrees", [3.0, 1.0, -0.5]
)  # uphill, the orbit of this gait folds between -2.5 and -2.6 deg
def test_the_followed_orbit_is_the_plant_s_own(walker, default_gait, degrees):
    # design_gait on the plant with the controller's own prediction (the RK4 step of 0.01 s, not the design's
    # 0.005 s) and to its own tolerance (1e-11)
    slope = math.radians(degrees)
    ctl = RHCController(
        walker, default_gait, dataclasses.replace(ESTIMATE, target=BeliefOrbit(tolerance=1e-11))
    )
    orbit = ctl.model.follow(ctl.state.orbit, _belief(ctl, slope, walker.params.MT))  # from level ground
    assert orbit is not ctl.state.orbit and orbit.failures == 0 and orbit.slope == slope
    try:
        own = design_gait(sloped_walker(slope), predictor_settings=ctl.settings.prediction)
    except Exception as exc:
        pytest.skip(f"design_gait finds no orbit on this slope to compare with: {exc}")
    np.testing.assert_allclose(orbit.target, own.torso_post, rtol=0, atol=1e-8)
    np.testing.assert_allclose(orbit.dq_plus, own.dq_plus, rtol=0, atol=1e-8)


def test_an_orbit_that_cannot_be_followed_keeps_the_last_one(walker, default_gait):
    ctl = RHCController(walker, default_gait, ESTIMATE)
    before = ctl.state.orbit
    after = ctl.model.follow(before, _belief(ctl, math.radians(8.0), 4.0))  # far beyond the gait's orbits
    assert after.failures == 1 and after.slope == before.slope == 0.0
    np.testing.assert_array_equal(after.target, before.target)


def test_on_the_plant_s_model_the_retargeted_orbit_is_walked_with_p_zero(walker, default_gait):
    # The controller believes the plant's slope from the start: its target is the plant's orbit, which the
    # p = 0 reference walks; the plans go to zero as the start's deviation (the level orbit's state) fades.
    slope = math.radians(2.0)
    ctl = RHCController(walker, default_gait, ESTIMATE)
    ctl.state = dataclasses.replace(ctl.state, belief=_belief(ctl, slope, walker.params.MT))
    res = simulate(sloped_walker(slope), ctl, default_gait.q_plus, default_gait.dq_plus, 6)
    assert res.ok, res.message
    last = [d for d in ctl.decisions if d.step == 5]
    assert max(float(np.max(np.abs(d.p))) for d in last) < 1e-3  # rad
    step = res.steps[-1]
    np.testing.assert_allclose([step.q_post[2], step.dq_post[2]], ctl.state.orbit.target, atol=1e-4)


@pytest.mark.parametrize("overrides", [(), ("model.rate=0.01,0.5",)], ids=["default", "earlier-rate"])
def test_the_default_walks_3_deg_uphill_and_settles(walker, default_gait, overrides):
    # The default controller from the level orbit's post-impact state on a 3 deg uphill slope it does
    # not know. The designed gait has no periodic orbit of its p = 0 reference there (the orbit folds near
    # -2.6 deg), so the orbit aimed at stays the last one followed; the estimate finds the slope, and the walk
    # settles onto a periodic orbit of the closed loop (its plans non-zero) within the suite's criteria: 30
    # steps within 150 N m, every step physical, the section state changing by at most 1e-3 from step to step
    # at the end, the speed within 15 % of the level orbit's. Measured: peak 143.9 N m, F_n >= 71.0 N,
    # friction <= 0.755, the estimate on -3.000 deg and 10.000 kg, a change of 5.4e-4 per step from step 19 on
    # (a 2-cycle), 0.909 m/s, one step lengthened to 0.9 s. With the model estimate at rhc-m's rate (0.01 rad,
    # 0.5 kg per decision) its plans fail narrowly (predicted errors about 4e-3) and land: the step
    # extension's shorter step, which beats a failed plan there but not its predicted error, must not be taken
    # (taken, it shortened steps 9, 10, 24 and 25 and the walk did not settle); it settles onto a 2-cycle
    # 3.0e-4 apart, 0.954 m/s.
    slope = math.radians(-3.0)
    settings = with_overrides(RHCSettings.recommended(), overrides)
    ctl = RHCController(walker, default_gait, settings)
    res = simulate(sloped_walker(slope), ctl, default_gait.q_plus, default_gait.dq_plus, 30)
    assert res.ok and len(res.steps) == 30, res.message
    assert max(float(np.max(st.max_abs_torque)) for st in res.steps) <= 150.0
    assert min(st.min_normal_force for st in res.steps) > 0.0
    assert max(st.max_friction_ratio for st in res.steps) <= settings.limits.mu
    assert ctl.decisions[-1].slope == pytest.approx(slope, abs=math.radians(0.01))
    assert min(st.duration for st in res.steps) >= default_gait.step_time - 0.01  # no step shortened
    z = [to_section(st.q_post, st.dq_post) for st in res.steps[-10:]]
    assert max(float(np.max(np.abs(b - a))) for a, b in zip(z, z[1:], strict=False)) <= 1e-3
    speed = sum(st.step_length for st in res.steps[-10:]) / sum(st.duration for st in res.steps[-10:])
    assert speed == pytest.approx(default_gait.speed, rel=0.15)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("slope_change", 0.0),
        ("mass_change", -1.0),
        ("tolerance", math.nan),
        ("max_iterations", 0),
        ("halvings", -1),
    ],
)
def test_belief_orbit_settings_are_checked(field, value):
    with pytest.raises(ControllerError, match=f"BeliefOrbit.{field}"):
        BeliefOrbit(**{field: value})


def test_without_settings_the_designed_orbit_is_kept(walker, default_gait):
    ctl = RHCController(walker, default_gait, RHCSettings(estimators=(ModelEstimator(),)))
    orbit = ctl.state.orbit
    assert ctl.model.follow(orbit, _belief(ctl, 0.03, 11.0)) is orbit
    designed = AimedOrbit.designed(default_gait, walker.params.MT)
    np.testing.assert_array_equal(orbit.target, designed.target)
    np.testing.assert_array_equal(orbit.target, default_gait.torso_post)


def test_a_belief_back_on_the_controller_s_model_aims_at_the_designed_orbit_again(walker, default_gait):
    """A belief that moved (a push the estimate briefly read as a slope) and came back: within the
    thresholds of the orbit it left, it would keep that orbit (whose post-impact torso is 1.4e-3 rad off the
    designed one for a believed slope of -1.5e-4 rad); within the thresholds of the controller's own model it
    aims at the designed orbit, the same object once there."""
    ctl = RHCController(walker, default_gait, ESTIMATE)
    designed = ctl.state.orbit
    assert designed.is_designed
    away = ctl.model.follow(designed, _belief(ctl, -1.5e-4, walker.params.MT))
    assert away is designed  # within slope_change (2e-4 rad) of where it was: kept
    away = ctl.model.follow(designed, _belief(ctl, -4e-4, walker.params.MT))
    assert not away.is_designed and away.slope == -4e-4
    near = ctl.model.follow(away, _belief(ctl, -2.5e-4, walker.params.MT))
    assert near is away  # moved by less than slope_change from the orbit aimed at, still off home
    back = ctl.model.follow(away, _belief(ctl, -1e-4, walker.params.MT + 5e-4))
    assert back.is_designed and back.model_mass == walker.params.MT
    np.testing.assert_array_equal(back.target, designed.target)
    np.testing.assert_array_equal(back.q_plus, designed.q_plus)
    assert ctl.model.follow(back, _belief(ctl, 0.0, walker.params.MT)) is back
