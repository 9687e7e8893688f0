"""The supervisors that decide between decision instants (lcw.rhc.supervisors.trigger): the event trigger
re-plans when the legs leave their reference, the plan check keeps such a decision only if the plan in force
falls; on the orbit neither acts."""

from __future__ import annotations

import math

import numpy as np
import pytest
from checks import assert_physical, hip_push, torso_errors

from lcw import simulate
from lcw.config import with_overrides
from lcw.errors import ControllerError
from lcw.planning.tracking import TrackingLimits, TrackingSettings
from lcw.rhc import EventTrigger, PlanCheck, ReferenceLegs, RHCController, RHCSettings


def _robust(**kw):
    base = dict(
        tracking=TrackingSettings(limits=TrackingLimits()), supervisors=(EventTrigger(interval=0.01),)
    )
    base.update(kw)
    return RHCSettings(**base)


def test_robust_settings_stay_on_the_orbit(walker, default_gait):
    g = default_gait
    ctl = RHCController(walker, g, _robust())
    res = simulate(walker, ctl, g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert max(torso_errors(g, res)) < 1e-8
    assert_physical(res)
    # nothing fires on the orbit: the tracking error stays far below the threshold
    assert not ctl.log.triggered
    assert [d.index for d in ctl.decisions if d.step == 1] == list(range(10))


def test_event_triggered_replanning_after_a_push_between_decisions(walker, default_gait):
    """A push at 0.375 s (decisions at 0.32 and 0.40 s): the error check at 0.38 s decides at once, and the
    new reference starts at the measured leg state (the tracker's PD error is gone)."""
    g = default_gait
    ctl = RHCController(walker, g, _robust())
    seen = {}
    update = ctl.update

    def spy(t, q, dq):
        update(t, q, dq)
        if ctl.log.triggered and ctl.log.triggered[-1] == t and "t" not in seen:
            seen.update(t=t, q=q.copy(), dq=dq.copy(), ref=ctl.reference.evaluate(t))

    ctl.update = spy
    res = hip_push(walker, g, ctl, 2.0, 0.375)
    assert res.ok, res.message
    assert_physical(res)
    assert seen and seen["t"] == pytest.approx(0.38)
    z, v, _ = seen["ref"]
    np.testing.assert_allclose(z, seen["q"][:2], atol=1e-9)
    np.testing.assert_allclose(v, seen["dq"][:2], atol=1e-9)
    assert torso_errors(g, res)[-1] < 1e-3


@pytest.mark.parametrize("kwargs", [{"interval": -0.01}, {"threshold": (0.0, 0.1)}, {"min_remaining": -1.0}])
def test_bad_trigger_settings_are_rejected(kwargs):
    with pytest.raises(ControllerError, match="EventTrigger"):
        EventTrigger(**kwargs)


def test_robust_settings_walk_through_sensor_noise(walker, default_gait):
    """State noise 1e-3 rad / 1e-2 rad/s held 5 ms (the disturbance scenario): the robust settings keep
    every step physical (the plain RHC slips in the first step, docs/ablations.md)."""
    from lcw.analysis.disturbances import NoisyController

    g = default_gait
    ctl = RHCController(walker, g, _robust(state=ReferenceLegs()))
    res = simulate(walker, NoisyController(ctl, 1e-3, 1e-2, period=0.005, seed=0), g.q_plus, g.dq_plus, 3)
    assert res.ok, res.message
    assert_physical(
        res, u_max=150.0 + 1e-9
    )  # the tracker holds |u| at 150 N m exactly when the limit is active


def test_the_plan_check_forgets_a_decision_whose_plan_in_force_stands(walker, default_gait):
    """A 2 N s hip push at 0.375 s under the paper's RHC with a plan check (0.005 s, 0.01 rad / 0.1 rad/s):
    the legs leave their reference, the check decides at once, finds the plan in force still standing and
    forgets its decision (in the log's checks, not in its decisions): the walk is the one without the check,
    to the integrator's accuracy (the check instants split its segments)."""
    g = default_gait
    runs = {}
    for name, supervisors in (
        ("plain", ()),
        ("checked", (PlanCheck(interval=0.005, threshold=(0.01, 0.1)),)),
    ):
        ctl = RHCController(walker, g, RHCSettings(supervisors=supervisors))
        runs[name] = (ctl, hip_push(walker, g, ctl, 2.0, 0.375))
    (plain, a), (checked, b) = runs["plain"], runs["checked"]
    assert a.ok and b.ok
    log = checked.log
    assert log.checks and not log.triggered  # checked, every time forgotten
    assert all(math.isfinite(r.initial_error) for r in log.checks)
    assert [d.t for d in log.decisions] == pytest.approx([d.t for d in plain.log.decisions], abs=1e-9)
    for x, y in zip(a.steps, b.steps, strict=True):
        np.testing.assert_allclose(y.q_post, x.q_post, atol=1e-9)


def test_the_plan_check_keeps_a_decision_that_replaces_a_falling_plan(walker):
    """The default controller without its rescue, a 7 N s backward torso push at 0.1 s of step 1: the plan in
    force falls from the pushed state; the check's first decision after the push (within 5 ms) finds a
    physical plan and is kept: it is in the log's decisions and among the triggered times."""
    from lcw.analysis.disturbances import Push
    from lcw.analysis.recovery import run_push
    from lcw.controllers import controller

    spec = controller("default", walker, overrides=("rescue=none", "extension=none"))
    built = []

    def build(w):
        built.append(spec.build(w))
        return built[-1]

    run_push(walker, build, spec.orbit(walker).z, Push("torso", -7.0, step=1, time=0.1), steps=4, tol=1e-3)
    log = built[-1].log
    kept = [r for r in log.checks if not math.isfinite(r.initial_error) and not r.failed]
    assert kept, [(r.t, r.initial_error, r.failed) for r in log.checks]
    first = kept[0]
    assert first.t in log.triggered and any(d is first for d in log.decisions)
    assert 0.9 - 1e-6 <= first.t <= 0.905 + 1e-6  # the check at or just after the push (step 1 at 0.8 s)


def test_the_checks_run_at_the_supervisors_intervals(walker, default_gait):
    settings = RHCSettings(supervisors=(PlanCheck(interval=0.005),))
    assert settings.check_intervals() == (0.005,)
    assert with_overrides(settings, ["check.interval=0.01"]).check_intervals() == (0.01,)
    with pytest.raises(ControllerError, match="PlanCheck.interval out of range"):
        PlanCheck(interval=0.0)
