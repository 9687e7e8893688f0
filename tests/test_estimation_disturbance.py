"""The disturbance observer of the RHC (lcw.rhc.estimation.disturbance, docs/estimation.md): a constant
torque delta on the unactuated row, estimated from the measured torso between decisions.

Checks: on the nominal model it estimates nothing and leaves the orbit alone; on a slope unknown to the
controller (gravity tilted in the ground frame) the estimate is the controller model's own residual
``a^T (M ddq + N + G)`` along the simulated walk (computed independently from the plant's forward
dynamics), which for a slope is the tilted gravity's torque about the stance foot; with it the 2-step
RHC settles on a new periodic orbit uphill."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_torso_on_target

from lcw import simulate
from lcw.errors import ControllerError
from lcw.model.point_mass import three_link
from lcw.model.variants import sloped_walker
from lcw.planning.tracking import TrackingSettings
from lcw.rhc import DisturbanceObserver, FreeStepEnd, RHCController, RHCSettings, TwoStepHorizon

TWO_STEP = {"horizon": TwoStepHorizon(), "step_end": FreeStepEnd()}


def _residual(model, plant, traj) -> np.ndarray:
    """a^T (M ddq + N + G) of the controller's model along the plant's simulated motion (N m), with the
    plant's accelerations from its forward dynamics under the recorded torques."""
    return np.array(
        [
            model.inverse_dynamics(q, dq, plant.forward_dynamics(q, dq, u)).sum()
            for q, dq, u in zip(traj.q, traj.dq, traj.u, strict=True)
        ]
    )


@pytest.mark.parametrize("two_step", [False, True])
def test_on_the_nominal_model_the_observer_estimates_nothing(walker, default_gait, two_step):
    g = default_gait
    settings = RHCSettings(estimators=(DisturbanceObserver(),), **(TWO_STEP if two_step else {}))
    ctl = RHCController(walker, g, settings)
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert max(abs(d.disturbance) for d in ctl.decisions) < 1e-6  # N m
    assert_torso_on_target(res, g.torso_post)


def test_the_estimate_is_the_models_residual_along_the_walk(walker, default_gait):
    """Uphill 2 deg, stiff leg tracking (100 rad/s, so that the legs are on the plan the prediction
    assumes): every mid-step estimate is a weighted average of the model's residual over the interval
    since the previous decision, i.e. it lies within the residual's range there (to 0.15 N m)."""
    g = default_gait
    plant = sloped_walker(math.radians(-2.0))
    settings = RHCSettings(
        estimators=(
            DisturbanceObserver(rate=math.inf),
        ),  # the plain Gauss-Newton estimate of the last interval
        tracking=TrackingSettings(frequency=100.0),
        **TWO_STEP,
    )
    ctl = RHCController(walker, g, settings)
    res = simulate(plant, ctl, g.q_plus, g.dq_plus, 2)
    assert res.ok, res.message
    tr = res.trajectory
    r = _residual(walker, plant, tr)
    assert np.all(r < -10.0)  # N m: the slope's torque is there, and it is large
    checked = 0
    for prev, d in zip(ctl.decisions[:-1], ctl.decisions[1:], strict=True):
        if d.index == 0 or d.step != prev.step:
            assert d.disturbance == prev.disturbance  # kept across the impact
            continue
        m = (tr.t >= prev.t - 1e-9) & (tr.t <= d.t + 1e-9)
        assert r[m].min() - 0.15 <= d.disturbance <= r[m].max() + 0.15
        checked += 1
    assert checked == 18


def test_uphill_the_two_step_rhc_settles_with_the_observer(walker, default_gait):
    """-2 deg, default tracking: 12 steps, a new periodic orbit, a constant estimate. For a slope gamma
    the missing torque about the stance foot is that of the tangential gravity, ``M g sin(gamma) y_c``
    (total mass M, centre-of-mass height y_c over the ground): the estimate has its sign and is within
    15 % of it (the legs' tracking errors are lumped into it too)."""
    g = default_gait
    gamma = math.radians(-2.0)
    plant = sloped_walker(gamma)
    ctl = RHCController(walker, g, RHCSettings(estimators=(DisturbanceObserver(),), **TWO_STEP))
    res = simulate(plant, ctl, g.q_plus, g.dq_plus, 12)
    assert res.ok, res.message
    z = np.array([np.concatenate([s.q_post, s.dq_post]) for s in res.steps])
    assert np.abs(np.diff(z[-4:], axis=0)).max() <= 1e-3  # rad, rad/s: periodic
    late = np.array([d.disturbance for d in ctl.decisions if d.step >= 9 and d.index == 5])
    assert np.ptp(late) < 0.02  # N m
    p = walker.params
    pm = three_link(p.m, p.MH, p.MT, p.r, p.l, p.g)
    tr = res.trajectory
    last = tr.step == res.steps[-1].index
    y_c = float(np.mean((np.cos(tr.q[last]) @ pm.lever.T) @ pm.mass) / pm.mass.sum())
    expected = pm.mass.sum() * p.g * math.sin(gamma) * y_c
    assert expected < -10.0 and late[-1] == pytest.approx(expected, rel=0.15)


def test_observer_settings_are_checked():
    with pytest.raises(ControllerError, match="DisturbanceObserver.gain"):
        DisturbanceObserver(gain=0.0)
    with pytest.raises(ControllerError, match="DisturbanceObserver.bound"):
        DisturbanceObserver(bound=-1.0)
    with pytest.raises(ControllerError, match="DisturbanceObserver.rate"):
        DisturbanceObserver(rate=0.0)
