"""The walking speed in the 3-D replay (lcw.visualization.speed_track): one bar per step at its landing foot,
as high as the step's measured speed, raised at the step's impact, a plate at the commanded speed.

The run is the replay tests' short PD walk (physics from :func:`lcw.simulate`, independent of the RHC); the
commanded speeds are given to it per step.
"""

from __future__ import annotations

import pytest
from test_replay import _commands, pd_walk

from lcw.errors import LcwError
from lcw.visualization import SpeedTrack, replay
from lcw.visualization.speed_track import BELOW, FAST, SLOW


@pytest.fixture(scope="module")
def run(walker):
    return pd_walk(walker)


@pytest.fixture(scope="module")
def track(run):
    return SpeedTrack(tuple(0.5 + 0.1 * k for k in range(len(run.steps))))


def test_marks_stand_at_each_landing_foot_at_its_impact(run, track):
    """The mark of step k stands where the next step's stance foot is and appears when that step starts; its
    height is the step's length over its duration (the simulator's records) times the scale."""
    marks = track.marks(run.steps)
    assert len(marks) == len(run.steps)
    for k, (m, s) in enumerate(zip(marks, run.steps, strict=True)):
        assert m["height"] == pytest.approx(s.step_length / s.duration * track.scale, rel=1e-12)
        assert m["level"] == pytest.approx(track.commanded[k] * track.scale, rel=1e-12)
        if k + 1 < len(run.steps):
            nxt = run.steps[k + 1]
            assert m["x"] == pytest.approx(nxt.stance_foot_x, abs=1e-9) and m["t"] == pytest.approx(
                nxt.t_start, abs=1e-9
            )
    as_int = [(c >> 16, (c >> 8) & 0xFF, c & 0xFF) for c in (marks[0]["colour"], marks[-1]["colour"])]
    assert as_int == [SLOW, FAST]  # the slowest and the fastest command of the run


def test_replay_scene_raises_a_bar_per_step_at_its_impact(walker, run, track, tmp_path):
    """In the HTML: a bar per step of the measured speed's height, below the ground until the step's impact
    frame and standing on it from then on; a plate at the commanded speed; the legend in the caption."""
    html = replay.write_replay(run, walker, tmp_path / "replay.html", speeds=track)
    text = html.read_text(encoding="utf-8")
    assert "grey plates: the commanded speed" in text
    cmds = _commands(text)
    objects = {c["path"]: c for c in cmds if c["type"] == "set_object"}
    transforms = {c["path"]: c["matrix"] for c in cmds if c["type"] == "set_transform"}
    anims = next(c for c in cmds if c["type"] == "set_animation")
    clips = {a["path"]: a["clip"] for a in anims["animations"]}
    fps = replay.ReplayOptions().fps
    t0 = run.trajectory.t[0]
    for k, m in enumerate(track.marks(run.steps)):
        base = f"/meshcat/lcw/world/speed/bar{k:04d}"
        geometry = objects[base]["object"]["geometries"][0]
        assert geometry["depth"] == pytest.approx(m["height"], rel=1e-12)  # a box's z side
        keys = {tr["name"]: tr["keys"] for tr in clips[base]["tracks"]}[".position"]
        impact = (m["t"] - t0) * fps
        for key in keys:
            x, _, z = key["value"]
            assert x == pytest.approx(m["x"], abs=1e-12)
            if key["time"] < impact:
                assert z + m["height"] / 2 == pytest.approx(-BELOW, abs=1e-12)  # top below the ground
            else:
                assert z - m["height"] / 2 == pytest.approx(0.0, abs=1e-12)  # standing on the ground
        assert keys[-1]["time"] == pytest.approx(impact, abs=1e-9)
        plate = transforms[f"/meshcat/lcw/world/speed/plate{k:04d}"]
        assert plate[14] == pytest.approx(m["level"], abs=1e-12)  # column-major: z of the translation


def test_bad_tracks_are_rejected(run):
    with pytest.raises(LcwError, match="commanded"):
        SpeedTrack((0.5, -1.0))
    with pytest.raises(LcwError, match="scale"):
        SpeedTrack((0.5,), scale=0.0)
    with pytest.raises(LcwError, match="2 commanded speeds for a run of 3 steps"):
        SpeedTrack((0.5, 0.6)).marks(run.steps)
