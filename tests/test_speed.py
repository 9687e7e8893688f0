"""Experiments across the gait family (lcw.studies.speed) and the analysis of one of its orbits under the
RHC (scripts/analyze.py --speed), on the short family segment (0.9 and 1.0 m/s, ``speed_family``)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from checks import assert_usage_error, load_script

from lcw.analysis import to_section
from lcw.studies.speed import member_checks


def test_member_checks_simulate_every_member(walker, speed_family):
    """Each member stepped once by the full simulator: a fixed point to 1e-6, within the torque bound and the
    friction cone with the planning margins."""
    family, settings, _ = speed_family
    rows = member_checks(walker, family)
    assert [r["speed"] for r in rows] == pytest.approx([0.9, 1.0])
    lim, mg = settings.limits, settings.margins
    for r, m in zip(rows, family.members, strict=True):
        assert r["simulated"] == "walking"
        assert r["fixed_point_error"] < 1e-6
        assert r["simulated_peak_torque"] <= lim.u_max - mg.torque
        assert max(r["max_friction_ratio"], r["impulse_friction_ratio"]) <= lim.mu - mg.friction
        assert r["min_normal_force"] >= mg.normal_force and r["lift_off_speed"] >= mg.lift_off
        assert r["step_length"] / r["step_time"] == pytest.approx(m.speed, rel=1e-12)


def test_analyze_certifies_the_rhc_on_a_family_orbit(walker, speed_family, family_cache, tmp_path, capsys):
    """analyze.py --controller rhc --speed 1.0: the paper's RHC's fixed point on the Poincaré section is the
    family orbit's own post-impact state (the RHC lands on its target), walked at 1.0 m/s, and it is stable
    (deadbeat to a few 1e-5), while the same orbit without control is unstable."""
    family, _, _ = speed_family
    member = family.member_at(1.0)
    out = tmp_path / "a.json"
    code = load_script("analyze.py").main(
        [
            "--controller",
            "rhc",
            "--speed",
            "1.0",
            "--no-basin",
            "--fixed-point-tol",
            "1e-8",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    assert "gait family 0.900-1.000 m/s" in capsys.readouterr().out
    data = json.loads(out.read_text())
    z = to_section(member.gait.q_plus, member.gait.dq_plus)
    np.testing.assert_allclose(data["fixed_point"], z, atol=1e-6)
    assert data["speed_m_per_s"] == pytest.approx(1.0, rel=1e-6)
    assert data["period_s"] == pytest.approx(member.gait.step_time, rel=1e-6)
    assert data["dominant"] < 1e-3
    assert max(data["speed"]["uncontrolled_multipliers"]) == pytest.approx(member.unstable_multiplier)
    assert member.unstable_multiplier > 1.0


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--speed", "1.3"], "outside the gait family: it reaches 0.900-1.000 m/s"),
        (["--speed", "0"], "--speed"),
        (["--speed", "1.0", "--controller", "hzd"], "HZD"),
    ],
)
def test_analyze_rejects_bad_speeds(family_cache, argv, message, capsys):
    assert_usage_error(load_script("analyze.py").main, argv + ["--no-basin"], message, capsys)


@pytest.mark.parametrize("name", ["rhc", "default"])
def test_step_reach_previews_the_first_decision_a_change_makes(walker, speed_family, name):
    """One step's reach from the 0.9 m/s orbit towards 1.0 m/s, in the orbit's own t_f and in the step times
    the ramp holds: the decision it previews for the duration a 0.9 -> 1.0 m/s change takes is the first
    decision that change makes (the same predicted torso error and plan). The preview plans from the orbit's
    post-impact state; the walk's decision, for the default, from its own prediction of that state
    (:class:`lcw.rhc.PredictedState`), which equals it to the prediction's accuracy (about 1e-9 here, 1e-6
    asserted in test_estimation_state): the two agree to 1e-6 relative then."""
    from lcw.controllers import ControllerRef, controller
    from lcw.rhc import SpeedRamp, SpeedSchedule
    from lcw.studies.speed import step_reach
    from lcw.walks import WalkOptions, run_walk

    family, _, _ = speed_family
    ramp = SpeedRamp()
    held = [
        t
        for t in ramp.step_times(family.member_at(1.0).gait.step_time, family.member_at(0.9).gait.step_time)
        if t
    ]
    rows = step_reach(walker, family, 0.9, [1.0], held, ControllerRef(name))
    assert [r["step_time"] for r in rows] == pytest.approx(
        [family.member_at(1.0).gait.step_time, *held], rel=1e-12
    )
    spec = controller(name, walker, speed=SpeedSchedule(((0, 0.9), (2, 1.0))), family=family, ramp=ramp)
    ctl = run_walk(spec, walker, WalkOptions(steps=3, torso_offset=0.0, torso_rate=0.0)).controller
    first = next(d for d in ctl.log.decisions if d.step == 2)
    row = next(r for r in rows if r["step_time"] == pytest.approx(ctl.durations[2], rel=1e-12))
    rel = 1e-9 if name == "rhc" else 1e-6
    assert row["predicted_error"] == pytest.approx(first.predicted_error, rel=rel, abs=1e-15)
    assert row["peak_torque"] == pytest.approx(first.peak_torque, rel=rel) and not row["failed"]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--changes", "0.9:1.0", "--step-time-holds", "3"], "step_time_holds"),
        (["--changes", "0.9:1.0", "--step-time-holds", "half"], "--step-time-holds"),
        (["--reach", "0.9:2.0"], "outside the gait family"),
        (["--reach", "0.9"], "--reach"),
        (["--changes", "0.9:1.0", "--max-speed-change", "-0.1"], "--max-speed-change"),
    ],
)
def test_family_script_rejects_bad_ramps_and_reaches(family_cache, tmp_path, argv, message, capsys):
    assert_usage_error(
        load_script("family.py").main, argv + ["--png", str(tmp_path / "f.png")], message, capsys
    )
