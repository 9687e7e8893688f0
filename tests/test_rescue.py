"""lcw.rhc.supervisors.rescue: when the orbit's virtual constraints take over a step, what they recover that
the plans do not, and what they leave to the plans; every walk on the full simulator (every step physical: the
simulator stops a walk at a slip, a lift-off or an early touchdown)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw.analysis.disturbances import Push
from lcw.analysis.recovery import run_push
from lcw.controllers import DEFAULT_CONTROLLER, controller
from lcw.errors import ControllerError
from lcw.rhc import EventTrigger, PathRescue, PlanCheck, RHCSettings


def _push(walker, push, overrides=()):
    spec = controller(DEFAULT_CONTROLLER, walker, overrides=overrides)
    built = []

    def build(model):
        built.append(spec.build(model))
        return built[-1]

    out = run_push(walker, build, spec.orbit(walker).z, push, steps=30, tol=1e-3)
    return out, built[-1]


def test_a_forward_torso_push_no_plan_survives_is_rescued_within_the_torque_bound(walker):
    """+12 N s on the torso at 0.1 s of step 1 (step 1 starts at 0.8 s): the first check after the push finds
    every plan falling; the virtual constraints hold the rest of the step, saturated at 150 N m, and the
    walker is back within 1e-3 of the orbit. Without the rescue the same push fails in step 1 (the walker
    falls, its stance foot held by the tracking's contact-feasible torque)."""
    push = Push("torso", 12.0, step=1, time=0.1)
    out, rhc = _push(walker, push)
    assert out.recovered and out.status == "walking", out.message
    assert out.peak_torque <= 150.0 * (1 + 1e-12)
    log = rhc.log
    assert (
        len(log.rescues) == 1 and 0.9 - 1e-6 <= log.rescues[0] <= 0.905 + 1e-6
    )  # the check at or after the push
    assert log.checks[-1].t == pytest.approx(log.rescues[0])  # it came from a check, not a decision instant
    step1 = [d for d in log.decisions if d.step == 1]
    assert all(d.t < log.rescues[0] for d in step1)  # the rescued step makes no more decisions
    assert rhc.plan is not None and rhc.plan.step > 1  # later steps plan again
    assert out.result.stats["scipy_segments"] == 0  # the rescue's law is integrated compiled too
    out, rhc = _push(walker, push, ["rescue=none", "check=none"])
    assert not out.recovered and out.status == "fell" and not rhc.log.rescues


def test_without_its_own_saturation_the_rescue_keeps_the_contact_limits(walker):
    """The same push with the rescue's saturation removed (``torque_limit=inf``): its feedback is scaled to
    the RHC's tracking limits (lcw.planning.virtual.PathLaw with a contact), so the torque still stays within
    their 150 N m and the stance foot in the friction cone (the walk is physical at every step), and the push
    is recovered as with the saturation."""
    out, rhc = _push(walker, Push("torso", 12.0, step=1, time=0.1), ["rescue.torque_limit=inf"])
    assert out.recovered and rhc.log.rescues, out.message
    assert out.peak_torque <= 150.0 * (1 + 1e-12)


def test_a_backward_push_is_left_to_the_plans(walker):
    """-10 N s on the hip at 0.1 s of step 1 leaves the walker with less energy than the orbit: no rescue,
    and the plans (with the step extension) recover it within the bound."""
    out, rhc = _push(walker, Push("hip", -10.0, step=1, time=0.1))
    assert out.recovered and out.peak_torque <= 150.0 * (1 + 1e-12), out.message
    assert not rhc.log.rescues


def test_a_small_push_is_left_to_the_plans(walker):
    out, rhc = _push(walker, Push("torso", 2.0, step=1, time=0.4))
    assert out.recovered and not rhc.log.rescues


def test_engagement_needs_a_falling_plan_no_saving_plan_and_surplus_energy(walker):
    rhc = controller(DEFAULT_CONTROLLER, walker).build(walker)
    rhc.start_step(0.0, rhc.model.gait.q_plus, rhc.model.gait.dq_plus)
    record = rhc.decisions[-1]
    r = PathRescue(miss=0.5)
    lost = dataclasses.replace(record, initial_error=math.inf, failed=True)
    calls = []

    def surplus(value):
        return lambda: calls.append(value) or value

    assert r.engages(lost, surplus(1.0)) and not r.engages(lost, surplus(-1.0))  # energy surplus only
    assert calls == [1.0, -1.0]
    assert not r.engages(
        dataclasses.replace(lost, initial_error=0.2), surplus(1.0)
    )  # the plan in force stands
    missed = dataclasses.replace(lost, failed=False, predicted_error=0.6)
    assert r.engages(missed, surplus(1.0)) and not PathRescue(miss=math.inf).engages(missed, surplus(1.0))
    assert not r.engages(dataclasses.replace(missed, predicted_error=0.4), surplus(1.0))  # a plan lands near
    assert calls == [1.0, -1.0, 1.0]  # the surplus is asked for only once the decision has found no plan


def test_the_rescue_saturates_at_the_plans_bound_unless_told(walker):
    rhc = controller(DEFAULT_CONTROLLER, walker).build(walker)
    path = rhc.model.orbit_path(PathRescue().degree)
    assert PathRescue().law(walker, path, 140.0).torque_limit == 140.0
    assert PathRescue(torque_limit=200.0).law(walker, path, 140.0).torque_limit == 200.0
    assert PathRescue(torque_limit=math.inf).law(walker, path, 140.0).torque_limit is None
    assert np.isfinite(path.energy(0.0))


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"miss": 0.0}, "miss"),
        ({"frequency": -1.0}, "frequency"),
        ({"frequency": math.inf}, "frequency"),
        ({"degree": 1}, "degree"),
        ({"degree": True}, "degree"),
        ({"degree": 4.0}, "degree"),
        ({"torque_limit": 0.0}, "torque_limit"),
        ({"torque_limit": "150"}, "torque_limit"),
    ],
)
def test_bad_rescue_settings_are_rejected(kwargs, field):
    with pytest.raises(ControllerError, match=f"PathRescue.{field}"):
        PathRescue(**kwargs)


def test_the_supervisors_check_instants_merge_into_the_schedule(walker, default_gait):
    """Each supervisor that watches the walker asks for its own check instants; the schedule takes the
    earliest one before the next decision instant and before the planned impact."""
    settings = RHCSettings(supervisors=(EventTrigger(interval=0.03), PlanCheck(interval=0.05)))
    assert settings.check_intervals() == (0.03, 0.05)
    from lcw.rhc import RHCController

    ctl = RHCController(walker, default_gait, settings)
    schedule = ctl.model.schedule()
    instants, t = [], 0.0
    while (t := schedule.next_update(t, 0.0, 0)) < 0.2:
        instants.append(round(t, 12))
    grids = [k * h for h in (0.03, 0.05, 0.08) for k in range(1, 8)]  # both checks and the decision instants
    assert instants == sorted({round(x, 12) for x in grids if x < 0.2})
    assert RHCSettings(supervisors=(PathRescue(),)).check_intervals() == ()


def test_on_the_orbit_the_rescue_changes_nothing(walker):
    """From the orbit with the torso off by (0.005 rad, 0.03 rad/s), as the benchmark walks: the legs stay on
    their reference, the check never decides, and the walk is the one without the rescue to the integrator's
    accuracy (the check instants only split its segments: measured 2.2e-11 in the post-impact states and
    3e-11 in the decisions' P)."""
    from lcw.analysis.section import from_section
    from lcw.sim import simulate

    runs = []
    for overrides in ((), ("rescue=none", "check=none")):
        spec = controller(DEFAULT_CONTROLLER, walker, overrides=overrides)
        q, dq = from_section(spec.orbit(walker).z)
        q[2] += 0.005
        dq[2] += 0.03
        rhc = spec.build(walker)
        res = simulate(walker, rhc, q, dq, 6)
        log = rhc.log
        assert res.ok and not log.rescues and not log.triggered and not log.checks
        runs.append((log.decisions, res.steps))
    (a, sa), (b, sb) = runs
    assert len(a) == len(b)
    assert all(np.max(np.abs(x.p - y.p)) < 1e-9 and abs(x.t - y.t) < 1e-9 for x, y in zip(a, b, strict=True))
    for x, y in zip(sa, sb, strict=True):
        assert np.max(np.abs(x.q_post - y.q_post)) < 1e-9 and np.max(np.abs(x.dq_post - y.dq_post)) < 1e-9


def test_the_walk_report_says_which_step_was_rescued(walker):
    from lcw.analysis.disturbances import Disturbances
    from lcw.walks import WalkOptions, run_walk

    spec = controller(DEFAULT_CONTROLLER, walker)
    options = WalkOptions(
        steps=4,
        torso_offset=0.0,
        torso_rate=0.0,
        disturbances=Disturbances(pushes=(Push("torso", 12.0, step=1, time=0.1),)),
    )
    report = run_walk(spec, walker, options)
    (rescue,) = report.rescues()
    assert rescue["step"] == 1 and abs(rescue["t_s"] - 0.9) < 1e-6
    assert report.to_json()["rescues"] == [rescue]
    assert "rescue: the orbit's virtual constraints held step 1 from t = 0.900 s" in report.summary()
    calm = run_walk(spec, walker, WalkOptions(steps=2))
    assert calm.rescues() == [] and "rescue" not in calm.summary()
    # 21 N s is more than the rescue holds: the walk ends in the rescued step, which is still named
    options = dataclasses.replace(
        options, disturbances=Disturbances(pushes=(Push("torso", 21.0, step=1, time=0.1),))
    )
    fell = run_walk(spec, walker, options)
    assert fell.fell and len(fell.rows) == 1 and [r["step"] for r in fell.rescues()] == [1]
