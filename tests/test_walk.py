"""run_walk and its report (lcw.walks), and the scripts/walk.py front end."""

from __future__ import annotations

import json

import numpy as np
import pytest
from checks import assert_usage_error, load_script

from lcw.analysis.section import torso_error
from lcw.errors import ControllerError
from lcw.walks import WalkOptions, impact_rotation, run_walk

STEP_KEYS = {
    "index",
    "duration",
    "q_pre",
    "dq_pre",
    "q_post",
    "dq_post",
    "impulse",
    "min_normal_force",
    "max_friction_ratio",
    "max_abs_torque",
    "torso_error",
    "qp_solves",
    "qp_failures",
}


@pytest.fixture(scope="module")
def report(walker, rhc_spec):
    rows = []
    rep = run_walk(
        rhc_spec, walker, WalkOptions(steps=3, torso_offset=0.004, torso_rate=-0.02), on_step=rows.append
    )
    rep.progress = rows
    return rep


def test_report_json_has_the_issue_format(report, default_gait):
    data = json.loads(json.dumps(report.to_json()))  # serializable
    assert {"params", "target", "steps", "status", "average_speed", "timing"} <= set(data)
    assert {"wall_time_s", "realtime_factor", "decision_time_median_s"} == set(data["timing"])
    assert data["status"] == "walking"
    assert set(data["target"]) == {"torso_post", "z2_final", "dz2_final"}
    np.testing.assert_allclose(data["target"]["torso_post"], default_gait.torso_post)
    assert len(data["steps"]) == 3
    for i, step in enumerate(data["steps"]):
        assert STEP_KEYS <= set(step)
        assert step["index"] == i
        assert len(step["q_pre"]) == 3 and len(step["max_abs_torque"]) == 2
        # post is the relabeled impact of pre (eq. 8): the legs swap
        assert step["q_post"][0] == pytest.approx(step["q_pre"][1], abs=1e-12)
        assert step["torso_error"] == pytest.approx(
            max(
                abs(step["q_post"][2] - default_gait.torso_post[0]),
                abs(step["dq_post"][2] - default_gait.torso_post[1]),
            )
        )
    assert data["average_speed"] == pytest.approx(report.result.distance / report.result.duration)
    assert data["timing"]["decision_time_median_s"] > 0


def test_report_converges_and_carries_what_the_figures_need(report):
    assert report.converged_at is not None and report.converged_at <= 1
    assert len(report.progress) == 3  # on_step was called per step, in order
    assert report.torso_errors == [row.torso_error for row in report.progress]
    for name in (
        "result",
        "walker",
        "u_max",
        "mu",
        "designed_cycle",
        "torso_target",
        "torso_errors",
        "tolerance",
    ):
        assert getattr(report, name) is not None
    cyc = report.designed_cycle
    assert cyc.t[0] == 0.0 and cyc.t[-1] == pytest.approx(report.spec.gait.step_time, abs=1e-6)
    assert "converged" in report.summary()


def test_on_lcws_engine_the_section_is_just_after_the_impact(report, default_gait):
    """The rigid impact is instantaneous: the landing leg does not turn in it (eq. 8 relabels the legs), so
    the section's torso error is the plain post-impact one, against the orbit's S1^f."""
    for row in report.rows:
        step = row.record
        assert impact_rotation(step) == 0.0
        assert row.torso_error == torso_error(step.q_post, step.dq_post, default_gait.torso_post)
    np.testing.assert_array_equal(report.orbit.torso_advance(0.0), [0.0, 0.0])


def test_on_mujoco_the_section_is_where_the_impact_ended(walker, rhc_spec, default_gait):
    """On MuJoCo the torso error is taken at the end of the impact against the orbit at the stance angle the
    landing leg reached by then, by hand from the per-tick record: the tick before the touchdown and the tick
    at the impact's end, the orbit's samples interpolated at the same stance-leg turn."""
    pytest.importorskip("mujoco", reason="the MuJoCo engine needs the mujoco package")
    from lcw.engines import MujocoEngine

    report = run_walk(rhc_spec, walker, WalkOptions(steps=3), engine=MujocoEngine())
    traj, cycle = report.result.trajectory, default_gait.cycle
    assert len(report.rows) == 3
    # (the run ends with the last impact: the per-tick record holds the ends of the others)
    for row, contact in zip(report.rows[:-1], report.result.contacts[:-1], strict=True):
        touchdown = int(np.searchsorted(traj.t, contact.touchdown - 1e-9))
        end = int(np.searchsorted(traj.t, contact.touchdown + contact.impact_duration - 1e-9))
        turn = traj.q[end, 0] - traj.q[touchdown - 1, 1]  # the landing leg was the swing leg before
        assert turn == pytest.approx(impact_rotation(row.record), abs=1e-12) and turn > 0.0
        i = int(np.searchsorted(cycle.q[:, 0], cycle.q[0, 0] + turn))  # the orbit's samples around it
        w = (cycle.q[0, 0] + turn - cycle.q[i - 1, 0]) / (cycle.q[i, 0] - cycle.q[i - 1, 0])
        orbit_q3 = (1 - w) * cycle.q[i - 1, 2] + w * cycle.q[i, 2]
        orbit_dq3 = (1 - w) * cycle.dq[i - 1, 2] + w * cycle.dq[i, 2]
        aimed = report.controller.log.aimed_at(row.record.index)
        expected = max(
            abs(traj.q[end, 2] - (aimed[0] + orbit_q3 - cycle.q[0, 2])),
            abs(traj.dq[end, 2] - (aimed[1] + orbit_dq3 - cycle.dq[0, 2])),
        )
        assert row.torso_error == pytest.approx(expected, rel=1e-9)


def test_options_are_validated():
    with pytest.raises(ControllerError, match="steps"):
        WalkOptions(steps=0)
    with pytest.raises(ControllerError, match="torso offset"):
        WalkOptions(torso_offset=1.5)
    with pytest.raises(ControllerError, match="tolerance"):
        WalkOptions(tolerance=0.0)


def _walk_script():
    return load_script("walk.py")


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--step-time", "-1"], "--step-time"),
        (["--decisions", "0"], "--decisions"),
        (["--steps", "abc"], "--steps"),
        (["--final-velocities", "1.0", "-2.0"], "come down"),
        (["--controller", "pid"], "--controller"),
        (["--out", "/proc/lcw-not-writable"], "cannot write"),
    ],
)
def test_walk_script_rejects_bad_options_cleanly(argv, message, capsys):
    walk = _walk_script()
    with pytest.raises(SystemExit) as exc:
        walk.main(argv)
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


@pytest.mark.parametrize(
    "argv, message",
    [
        (
            ["--engine-set", "impact_law.saturation=scale"],
            "--engine-set impact_law.saturation=scale: only the MuJoCo engine has these settings "
            "(add --engine mujoco)",
        ),
        (
            ["--engine", "lcw", "--control-rate", "500"],
            "--control-rate: only the MuJoCo engine has a control",
        ),
        (
            ["--engine", "mujoco", "--engine-set", "wings=1"],
            "--engine-set: override 'wings': MujocoSettings has no field or part 'wings'",
        ),
        (
            ["--engine", "mujoco", "--engine-set", "impact_law.saturation=bogus"],
            "override 'impact_law.saturation': TorsoServo.saturation must be one of clip, scale, weighted, "
            "got 'bogus'",
        ),
        (
            ["--engine", "mujoco", "--engine-set", "impact_law=zero"],
            "override 'impact_law': 'zero' is no kind",
        ),
        (
            ["--engine", "mujoco", "--engine-set", "mu=-1"],
            "override 'mu': MujocoSettings.mu must be in (0.0, ",
        ),
        (["--engine", "mujoco", "--engine-set", "mu"], "override 'mu' is not PATH=VALUE"),
        (
            ["--engine", "mujoco", "--engine-set", "timestep=0.003"],
            "override 'timestep': MujocoSettings: a control tick",
        ),
    ],
)
def test_walk_script_rejects_bad_engine_settings(argv, message, capsys):
    """Before any design or walk: exit status 2, the option and the path named."""
    assert_usage_error(_walk_script().main, ["--steps", "1", "--no-viz", *argv], message, capsys)


def test_the_engine_settings_reach_the_engine():
    """The engine walk.py's main builds (args.engine_ref.build()): --engine-set in order after
    --control-rate, each a field of the MujocoEngine's settings; without them the defaults, and on lcw's
    engine none (its own simulator)."""
    from lcw.engines import HeldTorques, MujocoEngine, MujocoSettings, TorsoServo

    walk = _walk_script()

    def engine(*argv: str):
        return walk.parse_args(["--no-viz", *argv])[1].engine_ref.build()

    scaled = engine("--engine", "mujoco", "--engine-set", "impact_law.saturation=scale")
    assert isinstance(scaled, MujocoEngine)
    assert scaled.settings == MujocoSettings(impact_law=TorsoServo(saturation="scale"))
    assert engine("--engine", "mujoco").settings == MujocoSettings()
    assert engine("--engine", "lcw") is None
    both = engine(
        "--engine",
        "mujoco",
        "--control-rate",
        "500",
        "--engine-set",
        "impact_law=hold",
        "--engine-set",
        "mu=0.6",
    )
    assert both.settings == MujocoSettings(control_rate=500.0, impact_law=HeldTorques(), mu=0.6)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--push", "knee:5:1:0.4"], "argument --push: 'knee:5:1:0.4': push point must be one of torso, hip"),
        (
            ["--push", "hip:5:1:0.85", "--controller", "hzd"],
            "argument --push: push 1 at 0.85 s is past the step",
        ),
        (["--push", "hip:5"], "argument --push: 'hip:5' is not POINT:IMPULSE:STEP:TIME"),
        (
            ["--plant-torso-mass", "-3"],
            "argument --plant-torso-mass: plant torso mass must be > 0 kg, got -3.0 kg",
        ),
        (["--slope-deg", "-10.5"], "argument --slope-deg: slope -10.5 deg is beyond +-10 deg"),
        (["--noise", "1e-3", "-0.1"], "argument --noise: noise sigma_dq must be >= 0 rad/s"),
        (["--random-push", "hip:0"], "argument --random-push: 'hip:0': random push sigma must be > 0 N s"),
        (["--random-push", "knee:1"], "argument --random-push: 'knee:1': random push point must be one of"),
        (["--random-push", "hip"], "argument --random-push: 'hip' is not POINT:SIGMA"),
        (["--random-push", "hip:x"], "argument --random-push: 'hip:x': SIGMA (N s) must be a number"),
        (["--random-push", "hip:1", "--seed", "-1"], "argument --seed: seed must be an integer >= 0"),
    ],
)
def test_walk_script_rejects_bad_disturbances(argv, message, capsys):
    walk = _walk_script()
    with pytest.raises(SystemExit) as exc:
        walk.main(["--steps", "1", "--no-viz", *argv])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_walk_script_records_every_disturbance_in_the_json(tmp_path, capsys):
    # One HZD step from its orbit with a push, a slope, a heavier plant torso and noise, all at once: the
    # report keeps its schema and records each of them; the push acts at its time in the step, on the plant.
    walk = _walk_script()
    out = tmp_path / "d.json"
    argv = [
        "--controller",
        "hzd",
        "--steps",
        "1",
        "--torso-offset",
        "0",
        "--torso-rate",
        "0",
        "--no-viz",
        "--push",
        "torso:-2:0:0.3",
        "--slope-deg",
        "0.5",
        "--plant-torso-mass",
        "10.4",
        "--noise",
        "1e-4",
        "1e-3",
        "--seed",
        "7",
        "--json",
        str(out),
    ]
    walk.main(argv)
    text = capsys.readouterr().out
    assert "disturbances: push -2 N s on the torso at 0.300 s of step 0; slope +0.5 deg" in text
    assert "push 1 at t = 0.300 s" in text
    data = json.loads(out.read_text())
    assert {"params", "target", "steps", "status", "average_speed", "timing"} <= set(data)
    for step in data["steps"]:
        assert STEP_KEYS <= set(step)
    d = data["disturbances"]
    assert (
        d["slope_deg"] == pytest.approx(0.5)
        and d["plant_torso_mass_kg"] == 10.4
        and d["model_torso_mass_kg"] == 10
    )
    assert d["noise"] == {"sigma_q_rad": 1e-4, "sigma_dq_rad_per_s": 1e-3, "hold_s": 0.005} and d["seed"] == 7
    (push,) = d["pushes"]
    assert push["point"] == "torso" and push["impulse_Ns"] == -2.0 and push["applied"]
    assert push["at_s"] == pytest.approx(0.3, abs=1e-12) and push["ground_impulse_Ns"][1] != 0.0
    assert data["params"]["walker"]["MT"] == 10.4  # the simulated walker


def test_walk_script_records_the_random_pushes_in_the_json(tmp_path, capsys):
    # Two HZD steps with a random push on each, drawn from --seed: the JSON records each push drawn, where it
    # acted (its time after its step's actual start), and the summary counts them.
    from lcw.analysis.disturbances import RandomPushes

    walk = _walk_script()
    out = tmp_path / "r.json"
    argv = ["--controller", "hzd", "--steps", "2", "--torso-offset", "0", "--torso-rate", "0", "--no-viz"]
    walk.main([*argv, "--random-push", "torso:0.5", "--seed", "5", "--json", str(out)])
    text = capsys.readouterr().out
    assert "random pushes N(0, (0.5 N s)^2) on the torso at a uniform phase of every step (seed 5)" in text
    data = json.loads(out.read_text())
    record = data["disturbances"]["random_pushes"]
    assert record["sigma_Ns"] == 0.5 and record["point"] == "torso" and len(record["drawn"]) == 2
    drawn = RandomPushes(0.5, "torso").draw(5, 2, data["params"]["step_time"])  # the orbit's step duration
    start = 0.0
    for entry, push, step in zip(record["drawn"], drawn, data["steps"], strict=True):
        assert entry["impulse_Ns"] == push.impulse and entry["time_s"] == push.time
        if entry["applied"]:
            assert entry["at_s"] == pytest.approx(start + entry["time_s"], abs=1e-9)
        start += step["duration"]
    applied = sum(e["applied"] for e in record["drawn"])
    assert f"{applied} of 2 random pushes acted" in text


def test_walk_script_runs_and_writes_json(tmp_path, capsys):
    walk = _walk_script()
    out = tmp_path / "r.json"
    code = walk.main(["--steps", "2", "--torso-rate", "0.02", "--no-viz", "--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "step" in text and "converged" in text
    data = json.loads(out.read_text())
    assert len(data["steps"]) == 2 and data["status"] == "walking"
    assert data["disturbances"]["pushes"] == [] and data["disturbances"]["noise"] is None
    assert "disturbances" not in text  # an undisturbed run says nothing about them


def test_walk_script_reports_an_impossible_gait(capsys):
    walk = _walk_script()
    with pytest.raises(SystemExit) as exc:
        walk.main(["--steps", "1", "--step-time", "0.6", "--final-velocities", "0.8", "-0.64", "--no-viz"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "no periodic orbit" in err and "Traceback" not in err


def test_hzd_baseline_walks_from_its_own_orbit(walker, hzd_spec):
    """--controller hzd: the run starts on the 2001 orbit (torso at pi/6) and the report says so."""
    rep = run_walk(hzd_spec, walker, WalkOptions(steps=2, torso_offset=0.0, torso_rate=0.0))
    assert rep.result.ok, rep.result.message
    # (the torso's output takes the whole step to settle: 1.7e-9 rad, -1.2e-7 rad/s left at the switch)
    assert rep.q0[2] == pytest.approx(np.pi / 6, abs=1e-8)
    data = rep.to_json()
    assert data["params"]["controller"] == "hzd"
    np.testing.assert_allclose(data["target"]["z2_final"], [np.pi / 8, -np.pi / 8], atol=1e-6)
    # On its own periodic orbit, each step returns to the start state (Newton residual ~1e-10).
    for row in rep.rows:
        assert row.torso_error < 1e-6
        assert row.record.duration == pytest.approx(data["params"]["step_time"], abs=1e-6)
    assert rep.designed_cycle is not None and rep.designed_cycle.q[0, 2] == pytest.approx(np.pi / 6, abs=1e-8)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--speed-schedule", "0:0.9,4:1.0,4:0.9"], "must increase"),
        (["--speed-schedule", "0:0.9,4"], "not STEP:SPEED"),
        (["--speed-schedule", "0:0.9,four:1.0"], "STEP must be an integer"),
        (["--speed", "2.5"], "outside the gait family: it reaches 0.900-1.000 m/s"),
        (["--speed-schedule", "0:0.9,3:0.2"], "outside the gait family"),
        (["--speed", "-1"], "--speed"),
        (["--speed", "0.9", "--speed-schedule", "0:0.9"], "not allowed with"),
        (["--speed", "0.9", "--controller", "hzd"], "HZD"),
        (["--speed", "0.9", "--step-time", "0.7"], "do not apply"),
        (["--max-speed-change", "0.1"], "needs --speed"),
    ],
)
def test_walk_script_rejects_bad_speed_commands(family_cache, argv, message, capsys):
    assert_usage_error(_walk_script().main, argv + ["--steps", "2", "--no-viz"], message, capsys)


def test_walk_script_walks_a_speed_schedule(family_cache, tmp_path, capsys):
    """The paper's RHC, 0.9 -> 1.0 m/s at most 0.05 m/s per step: step 2 walks the orbit between the two
    members (0.95 m/s, interpolated and solved), step 3 the 1.0 m/s one; each step's measured speed is the one
    it aimed at."""
    walk = _walk_script()
    out = tmp_path / "r.json"
    argv = [
        "--controller",
        "rhc",
        "--speed-schedule",
        "0:0.9,2:1.0",
        "--max-speed-change",
        "0.05",
        "--steps",
        "4",
        "--no-viz",
    ]
    code = walk.main(argv + ["--json", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "1 m/s from step 2 settled in 2 steps" in text and "v (m/s)" in text
    data = json.loads(out.read_text())
    assert [s["target_speed"] for s in data["steps"]] == [0.9, 0.9, 1.0, 1.0]
    assert [s["planned_speed"] for s in data["steps"]] == [0.9, 0.9, 0.95, 1.0]
    assert [s["speed"] for s in data["steps"]] == pytest.approx([0.9, 0.9, 0.95, 1.0], rel=1e-6)
    assert all(s["torso_error"] < 1e-4 for s in data["steps"])
    assert data["speed_command"]["changes"][1]["steps"] == 2
    assert data["speed_command"]["schedule"] == [[0, 0.9], [2, 1.0]]
    assert data["speed_command"]["max_change_per_step"] == 0.05


def test_on_a_slope_the_default_converges_to_the_orbit_it_aims_at(walker, default_gait):
    # The default RHC moves its target to the believed plant's orbit; the per-step torso error is measured
    # against that target, which on the 1 deg plant is not the level orbit's. From the script's default start
    # (torso off by 0.03 rad, 0.2 rad/s) the estimate leaves step 0 off the plant (the state estimate blends
    # the torso) and then relaxes onto it at a capped rate: the torso error is within 1e-3 of the moving
    # target from step 13 on.
    import math

    from lcw.analysis.disturbances import Disturbances
    from lcw.controllers import DEFAULT_CONTROLLER, controller

    spec = controller(DEFAULT_CONTROLLER, walker, gait=default_gait)
    rep = run_walk(spec, walker, WalkOptions(steps=15, disturbances=Disturbances(slope=math.radians(1.0))))
    assert not rep.fell and len(rep.rows) == 15 and rep.converged_at is not None and rep.converged_at <= 13, (
        rep.summary()
    )
    last = rep.rows[-1].record
    level = np.hypot(
        last.q_post[2] - default_gait.torso_post[0], last.dq_post[2] - default_gait.torso_post[1]
    )
    assert level > 1e-2  # rad: the plant's orbit is another one
