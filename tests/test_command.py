"""Walking speed on command (lcw.rhc.command): the schedule and the ramp, retargeting the RHC between steps,
and a walk that reaches every commanded speed of the short family segment (``speed_family``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from lcw.controllers import DEFAULT_CONTROLLER, controller
from lcw.errors import ControllerError
from lcw.rhc import RHCController, SpeedRamp, SpeedSchedule
from lcw.walks import WalkOptions, run_walk


def test_schedule_parses_and_answers_per_step():
    s = SpeedSchedule.parse("0:0.6, 8:1.0,16:0.8")
    assert s.entries == ((0, 0.6), (8, 1.0), (16, 0.8))
    assert [s.commanded(k) for k in (0, 7, 8, 15, 16, 100)] == [0.6, 0.6, 1.0, 1.0, 0.8, 0.8]
    assert SpeedSchedule.constant(0.9).entries == ((0, 0.9),) and s.text() == "0:0.6,8:1,16:0.8"


@pytest.mark.parametrize(
    "text, message",
    [
        ("0:0.6,8:1.0,8:0.8", "must increase"),
        ("0:0.6,8:1.0,4:0.8", "must increase"),
        ("0:0.6,8", "not STEP:SPEED"),
        ("0:0.6,x:1.0", "STEP must be an integer"),
        ("0:0.6,8:fast", "SPEED a number"),
        ("3:0.6", "starts at step 0"),
        ("0:-0.6", "> 0 m/s"),
        ("0:nan", "> 0 m/s"),
        ("", "not STEP:SPEED"),
    ],
)
def test_bad_schedules_are_rejected_with_the_entry(text, message):
    with pytest.raises(ControllerError, match=message):
        SpeedSchedule.parse(text)


def test_ramp_tries_the_farthest_speed_first_and_keeps_to_its_bound():
    ramp = SpeedRamp(max_change=0.1, resolution=0.025)
    assert ramp.candidates(0.6, 1.0) == pytest.approx([0.7, 0.675, 0.65, 0.625])
    assert ramp.candidates(0.6, 0.65) == pytest.approx([0.65, 0.625])
    assert ramp.candidates(0.8, 0.8) == [0.8]
    tried = []

    def preview(v, ok_from=0.66):
        tried.append(v)
        return type("R", (), {"failed": False, "predicted_error": 0.0 if v <= ok_from else 1.0})()

    assert ramp.planned(0.6, 1.0, preview) == pytest.approx(0.65)  # the farthest that lands
    assert tried == pytest.approx([0.7, 0.675, 0.65])
    with pytest.raises(ControllerError, match="resolution"):
        SpeedRamp(max_change=0.01, resolution=0.025)


def test_retarget_gives_the_controller_built_on_that_gait(walker, speed_family):
    """Deciding from the same post-impact state: an RHC retargeted from the 0.9 m/s orbit to the 1.0 m/s one
    plans exactly what an RHC built on the 1.0 m/s orbit plans."""
    family, _, _ = speed_family
    slow, fast = (m.gait for m in family.members)
    q, dq = slow.q_plus.copy(), slow.dq_plus.copy()
    built = RHCController(walker, fast)
    built.start_step(0.0, q, dq)
    moved = RHCController(walker, slow)
    preview = moved.preview(fast, 0.0, q, dq)
    assert moved.decisions == [] and moved.plan is None  # a preview changes nothing
    moved.retarget(fast)
    moved.start_step(0.0, q, dq)
    np.testing.assert_array_equal(moved.plan.P, built.plan.P)
    assert (
        moved.decisions[-1].predicted_error == built.decisions[-1].predicted_error == preview.predicted_error
    )
    assert moved.next_update(0.0) == built.next_update(0.0) == pytest.approx(fast.step_time / 10)


def test_retarget_keeps_the_belief_and_its_orbit_follows_the_new_gait(walker, speed_family):
    """With the model belief (:class:`lcw.rhc.BeliefOrbit`): retargeted from the 0.9 to the 1.0 m/s orbit,
    the RHC keeps its belief (a 1 degree slope) and aims at the new gait's orbit on that slope, the one a
    controller built on the 1.0 m/s orbit follows to from the same belief."""

    from lcw.rhc import BeliefOrbit, ModelEstimator, RHCSettings
    from lcw.rhc.estimation import believed_predictor

    family, _, _ = speed_family
    slow, fast = (m.gait for m in family.members)
    settings = RHCSettings(estimators=(ModelEstimator(),), target=BeliefOrbit())
    slope = math.radians(1.0)

    def believing(gait):
        ctl = RHCController(walker, gait, settings)
        predictor = believed_predictor(ctl.model.context, slope, walker.params.MT)
        belief = dataclasses.replace(ctl.belief, slope=slope, predictor=predictor)
        orbit = ctl.model.follow(ctl.state.orbit, belief)
        assert orbit is not ctl.state.orbit
        ctl.state = dataclasses.replace(ctl.state, belief=belief, orbit=orbit)
        return ctl

    moved, built = believing(slow), believing(fast)
    moved.retarget(fast)
    assert moved.belief.slope == slope and moved.state.orbit.gait is fast
    np.testing.assert_array_equal(
        moved.state.orbit.target, fast.torso_post
    )  # designed until the next decision
    followed = moved.model.follow(moved.state.orbit, moved.belief)
    np.testing.assert_allclose(followed.target, built.state.orbit.target, rtol=0, atol=1e-9)
    assert np.max(np.abs(built.state.orbit.target - fast.torso_post)) > 1e-3  # the slope moves the orbit


def test_a_schedule_reaches_every_target_speed(walker, speed_family):
    """0.9 -> 1.0 -> 0.9 m/s: each change settles to 1 % within 5 steps, every step physical and within the
    torque bound, the torso on each new orbit."""
    family, _, _ = speed_family
    spec = controller("rhc", walker, speed=SpeedSchedule.parse("0:0.9,2:1.0,7:0.9"), family=family)
    report = run_walk(spec, walker, WalkOptions(steps=11, torso_offset=0.0, torso_rate=0.0))
    assert report.result.ok, report.result.message
    assert report.peak_torque <= spec.limits.u_max
    changes = report.speed_changes()
    assert [c["speed"] for c in changes] == [0.9, 1.0, 0.9]
    assert all(c["steps"] is not None and c["steps"] <= 5 for c in changes), changes
    ctl = report.controller
    for k, row in enumerate(report.rows):  # the step ends where it aims, after the duration it planned
        assert row.record.duration == pytest.approx(ctl.durations[k], rel=1e-6)
        assert row.speed == pytest.approx(
            row.planned_speed * ctl.step_gait(k).step_time / ctl.durations[k], rel=1e-6
        )
    assert report.torso_errors[-1] < 1e-6 and report.torso_errors[6] < 1e-6
    data = report.to_json()
    assert [s["target_speed"] for s in data["steps"]] == [0.9] * 2 + [1.0] * 5 + [0.9] * 4
    assert data["speed_command"]["changes"] == changes and math.isclose(data["steps"][-1]["speed"], 0.9)


def test_the_hzd_and_gait_parameters_refuse_a_speed_command(walker, speed_family):
    family, _, _ = speed_family
    with pytest.raises(ControllerError, match="HZD"):
        controller("hzd", walker, speed=SpeedSchedule.constant(0.9))
    from lcw.gait import GaitParameters

    with pytest.raises(ControllerError, match="gait family"):
        controller(
            "rhc", walker, speed=SpeedSchedule.constant(0.9), family=family, gait_params=GaitParameters()
        )


def _change_walk(walker, family, overrides=(), ramp=None):
    spec = controller(
        DEFAULT_CONTROLLER,
        walker,
        speed=SpeedSchedule.parse("0:0.9,2:1.0,6:0.9"),
        family=family,
        overrides=overrides,
        ramp=ramp,
    )
    return spec, run_walk(spec, walker, WalkOptions(steps=9, torso_offset=0.0, torso_rate=0.0))


def test_the_default_controller_follows_a_schedule_onto_each_orbit(walker, speed_family):
    """The default controller (model belief, reference legs, a large torque-change weight against noise):
    0.9 -> 1.0 -> 0.9 m/s settles to 1 % within 5 steps (2 and 1), every step physical and within the torque
    bound, and every step lands on the orbit it aimed at (torso error <= 5e-4, where the walk counts as
    converged at 1e-3). Without the torque-change transition weight (the commanded change weighed like a
    noise-made error) and every step at its orbit's own t_f, the ramp finds no larger change that lands and
    creeps by 0.025 m/s per step: 1.0 -> 0.9 m/s is not reached within the 3 steps."""
    family, _, _ = speed_family
    spec, report = _change_walk(walker, family)
    assert report.result.ok, report.result.message
    assert report.peak_torque <= spec.limits.u_max
    changes = report.speed_changes()
    assert [c["speed"] for c in changes] == [0.9, 1.0, 0.9]
    assert [c["steps"] for c in changes] == [1, 2, 1], changes
    assert max(report.torso_errors) <= 5e-4, report.torso_errors
    assert report.speed_track.commanded == tuple(report.target_speeds)  # the replay's speed bars
    ctl = report.controller
    for k, row in enumerate(report.rows):  # its free step end moves the end of a step of the change a little
        assert row.record.duration == pytest.approx(ctl.durations[k], rel=1e-6)
        assert row.speed == pytest.approx(
            row.planned_speed * ctl.step_gait(k).step_time / ctl.durations[k], rel=5e-3
        )
    _, before = _change_walk(
        walker, family, ["torque_change.transition_weight=none"], SpeedRamp(step_time_holds=())
    )
    assert before.result.ok and before.speed_changes()[2]["steps"] is None
    assert np.max(np.abs(np.diff(before.planned_speeds))) == pytest.approx(0.025, abs=1e-9)


def test_ramp_tries_each_speed_at_its_own_step_time_then_held_towards_the_previous_one():
    ramp = SpeedRamp(max_change=0.1, resolution=0.05, step_time_holds=(0.5, 1.0))
    assert ramp.step_times(0.7, 0.9) == pytest.approx([None, 0.8, 0.9], abs=1e-12)
    assert ramp.step_times(0.7, 0.7) == [None]  # no other duration to hold
    tried = []

    def preview(v, t):
        tried.append((v, t))
        return type("R", (), {"failed": False, "predicted_error": 0.0 if (v <= 0.65 or t == 0.9) else 1.0})()

    assert ramp.choose(0.6, 1.0, preview, lambda v: ramp.step_times(0.7, 0.9)) == (0.7, 0.9)
    assert tried == [(0.7, None), (0.7, pytest.approx(0.8)), (0.7, 0.9)]
    assert SpeedRamp(step_time_holds=()).step_times(0.7, 0.9) == [None]
    for bad in ((0.0,), (2.5,), (math.nan,), [0.5]):
        with pytest.raises(ControllerError, match="step_time_holds"):
            SpeedRamp(step_time_holds=bad)


def test_retime_changes_the_step_time_only_and_checks_it(walker, default_gait):
    ctl = RHCController(walker, default_gait)
    for bad in (-0.1, 0.0, 3.5, math.inf, "1.0"):
        with pytest.raises(ControllerError, match="step time"):
            ctl.retime(bad)
    ctl.retime(1.1 * default_gait.step_time)
    assert ctl.step_time == pytest.approx(1.1 * default_gait.step_time) and not ctl.state.retargeted
    np.testing.assert_array_equal(ctl.state.orbit.target, default_gait.torso_post)


def test_the_default_controller_speeds_up_from_0_8_to_1_2_within_5_steps(walker):
    """0.8 -> 1.2 m/s under the default controller, on orbits designed from the family's parameters at 0.8,
    1.0 and 1.2 m/s (docs/howto/speed.md) and a ramp of 0.2 m/s: a step lasting its new orbit's own t_f does
    not land on the 1.0 m/s orbit from the 0.8 m/s one (the hips cannot move the torso that far in the
    shorter step within the 140 N m and friction margins); held towards the previous step's duration it
    does, and the change settles to 1 % of 1.2 m/s within 5 steps, every step physical (full simulator:
    |u| <= 150 N m, stance and impulse within the friction cone, F_n > 0, the trailing foot lifting off),
    each step of the change ending on the orbit it aimed at. Without the held step times no plan of step 3
    lands: the rescue's virtual constraints take that step over from its start (lcw.rhc.PathRescue, which
    reviews a step's first decision too; the step then runs at 1.53 m/s, 28 % above the command), and
    without the rescue either 1.2 m/s is not reached within those 5 steps."""
    from lcw.config import with_overrides
    from lcw.gait import GaitParameters, design_gait
    from lcw.rhc import RHCSettings, SpeedCommandedRHC
    from lcw.sim import SimulationOptions, simulate

    settings = RHCSettings.recommended()
    table = {
        0.8: (0.3926, 0.9565, (1.814, 1.199)),
        1.0: (0.4054, 0.7887, (2.008, 1.500)),
        1.2: (0.4197, 0.6792, (2.160, 1.111)),
    }
    gaits = [
        design_gait(walker, GaitParameters(a, t, v, settings.limits), verify=False)
        for a, t, v in table.values()
    ]
    speeds = [2 * walker.params.r * math.sin(g.params.step_angle) / g.step_time for g in gaits]

    def walk(ramp, settings=settings):
        rhc = RHCController(walker, gaits[0], settings)
        command = SpeedSchedule(((0, speeds[0]), (2, speeds[2])))
        ctl = SpeedCommandedRHC(
            rhc, command, lambda v: gaits[int(np.argmin(np.abs(np.subtract(speeds, v))))], ramp
        )
        res = simulate(
            walker, ctl, gaits[0].q_plus, gaits[0].dq_plus, 8, SimulationOptions(mu=settings.limits.mu)
        )
        return ctl, res

    ctl, res = walk(SpeedRamp(max_change=0.2, resolution=0.2))
    assert res.ok, res.message
    measured = [s.step_length / s.duration for s in res.steps]
    assert all(abs(v - speeds[2]) <= 0.01 * speeds[2] for v in measured[6:]), (
        measured
    )  # step 6: the 5th at 1.2
    lim = settings.limits
    for s in res.steps:
        assert np.max(s.max_abs_torque) <= lim.u_max and s.max_friction_ratio <= lim.mu
        assert (
            s.impulse_friction_ratio <= lim.mu and s.min_normal_force > 0 and s.trailing_foot_velocity[1] > 0
        )
    assert any(
        abs(ctl.durations[k] - ctl.step_gait(k).step_time) > 0.05 for k in range(2, 8)
    )  # the lever acts
    for k, s in enumerate(res.steps[2:5], start=2):  # each step of the change lands on the orbit it aimed at
        target = ctl.step_gait(k).torso_post
        assert np.max(np.abs([s.q_post[2] - target[0], s.dq_post[2] - target[1]])) <= 1e-3
    assert not ctl.log.rescues
    plain_ramp = SpeedRamp(max_change=0.2, resolution=0.2, step_time_holds=())
    rescued, plain = walk(plain_ramp)
    assert rescued.log.rescues and all(
        plain.steps[3].t_start <= t < plain.steps[4].t_start for t in rescued.log.rescues
    )
    assert plain.steps[3].step_length / plain.steps[3].duration > 1.2 * speeds[2]
    _, plain = walk(plain_ramp, with_overrides(settings, ["rescue=none", "check=none"]))
    slow = [s.step_length / s.duration for s in plain.steps]
    assert not (plain.ok and all(abs(v - speeds[2]) <= 0.01 * speeds[2] for v in slow[6:]))
