"""The MeshCat replay: physical legs across impacts, swing-leg clearance, the HTML, and a browser test.

The run is a short walk (3 steps) under a plain PD controller (swing leg to a fixed forward angle, torso
held upright): physics from :func:`lcw.simulate`, independent of the RHC.
"""

from __future__ import annotations

import base64
import os
import re
import signal
import subprocess
import sys
import textwrap
import time
import urllib.request

import numpy as np
import pinocchio as pin
import pytest
import umsgpack

import lcw
from lcw.visualization import browser, geometry, replay

STEPS = 3


def pd_walk(walker: lcw.Walker, steps: int = STEPS) -> lcw.SimulationResult:
    """A few physical steps: swing leg driven to q2 = -0.45 rad, torso held at 0.1 rad (PD)."""

    def u(t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        u2 = -40.0 * (q[1] + 0.45) - 10.0 * dq[1]
        torso = -300.0 * (q[2] - 0.1) - 40.0 * dq[2]  # generalized force on q3 is -(u1 + u2)
        return np.array([-u2 - torso, u2])

    result = lcw.simulate(walker, lcw.FunctionController(u), [-0.35, 0.35, 0.1], [1.5, -1.0, 0.0], steps)
    assert result.ok, result.message
    return result


@pytest.fixture(scope="module")
def run(walker):
    return pd_walk(walker)


@pytest.fixture(scope="module")
def frames(walker, run):
    return replay.replay_frames(walker, run.trajectory, run.steps)


@pytest.fixture(scope="module")
def html(walker, run, tmp_path_factory):
    return replay.write_replay(run, walker, tmp_path_factory.mktemp("replay") / "replay.html")


# ---------------------------------------------------------------------------------------------- geometry
def test_geometry_has_two_matching_legs_and_a_body(walker):
    geo = geometry.walker_geometry(walker)
    assert {name for name, _, _ in geo.segments} == {"lower", "upper"}
    n_leg = sum(len(a) + len(b) for a, b in geo.leg_parts.values())
    n_body = sum(len(p) for p in geo.body_parts.values())
    assert n_leg + n_body == len(geo.model.geometryObjects)
    colours_a = {p.colour for a, _ in geo.leg_parts.values() for p in a}
    colours_b = {p.colour for _, b in geo.leg_parts.values() for p in b}
    assert len(colours_a) == 1 and len(colours_b) == 1 and colours_a != colours_b
    for a, b in geo.leg_parts.values():
        assert len(a) == len(b) > 0
        for pa, pb in zip(a, b, strict=True):  # twins: same shape, same place on their joints
            assert type(pa.geometry) is type(pb.geometry)
            np.testing.assert_allclose(pa.local, pb.local, atol=1e-12)
    names = {walker.full_model.names[j] for j in geo.body_parts}
    assert names == {"stance_telescope", "torso_hip"}  # the joints of the hip link (hip mass) and the torso


# ---------------------------------------------------------------------------------------------- frames
def _foot(frames, leg: str) -> np.ndarray:
    """World (x, z) of a physical leg's foot: the origin of its lower segment's joint frame."""
    return frames.transforms[f"walker/leg_{leg}/lower"][:, [0, 2], 3]


def test_frames_play_at_real_speed(frames, run):
    t = run.trajectory.t
    assert frames.t[0] == t[0] and frames.t[-1] == t[-1]
    dt = np.diff(frames.t)
    assert np.all(dt > 0) and np.all(dt <= 1.0 / 30.0 + 1e-12)
    assert len(frames.t) == pytest.approx((t[-1] - t[0]) * 30.0, abs=2)


def test_stance_foot_of_each_physical_leg_rests_on_the_ground(walker, frames, run):
    """Leg A is the stance leg on even steps, leg B on odd ones: that foot sits at the stance-foot x."""
    for k, rec in enumerate(run.steps):
        rows = frames.step == k
        stance = _foot(frames, "A" if k % 2 == 0 else "B")[rows]
        np.testing.assert_allclose(stance[:, 0], rec.stance_foot_x, atol=1e-12)
        np.testing.assert_allclose(stance[:, 1], 0.0, atol=1e-12)
    # Hip at r (sin q1, cos q1) from the stance foot; the torso frame pitched by q3 about +y.
    q = run.trajectory.q[frames.sample]
    r = walker.params.r
    hip = frames.transforms["walker/body/hip"][:, [0, 2], 3]
    np.testing.assert_allclose(
        hip[:, 0], run.trajectory.stance_foot_x[frames.sample] + r * np.sin(q[:, 0]), atol=1e-12
    )
    np.testing.assert_allclose(hip[:, 1], r * np.cos(q[:, 0]), atol=1e-12)
    rot = frames.transforms["walker/body/torso"][:, :3, :3]
    np.testing.assert_allclose(np.arctan2(rot[:, 0, 2], rot[:, 2, 2]), q[:, 2], atol=1e-12)
    # The world moves forward: each step starts where the previous swing foot landed.
    for a, b in zip(run.steps, run.steps[1:], strict=False):
        assert b.stance_foot_x == pytest.approx(a.stance_foot_x + a.step_length, abs=1e-12)
        assert a.step_length > 0.3


def test_physical_legs_move_continuously_across_impacts(walker, frames, run):
    """No part of a physical leg teleports between frames; the model's chains would (relabeling, eq. 8)."""
    max_jump = 0.0
    for mats in frames.transforms.values():
        jumps = np.linalg.norm(np.diff(mats[:, :3, 3], axis=0), axis=1)
        max_jump = max(max_jump, float(jumps.max()))
    # Feet and hip move at most a few m/s: < 0.15 m per frame at 30 fps.
    assert max_jump < 0.15
    # The model's swing-chain foot jumps by a whole step at each impact.
    q = run.trajectory.q[frames.sample]
    model_swing_x = run.trajectory.stance_foot_x[frames.sample] + walker.params.r * (
        np.sin(q[:, 0]) - np.sin(q[:, 1])
    )
    assert np.abs(np.diff(model_swing_x)).max() > 0.5


def test_swing_foot_clears_the_ground_with_the_telescope(walker, frames, run):
    """Full-model kinematics (telescope joint set to the retraction) puts the swing foot above the profile."""
    model, data = walker.full_model, walker.full_model.createData()
    fid = model.getFrameId("swing_foot")
    phase = replay.step_phase(run.trajectory, run.steps)[frames.sample]
    q = run.trajectory.q[frames.sample]
    heights = []
    for f in range(len(frames.t)):
        qf = walker.full_configuration(q[f], (0.0, 0.0), (0.0, float(frames.retraction[f])))
        pin.framesForwardKinematics(model, data, qf)
        heights.append(data.oMf[fid].translation[2])
    heights = np.array(heights)
    profile = 0.05 * np.sin(np.pi * phase)
    assert np.all(heights >= profile - 1e-9)
    assert np.all(frames.retraction >= 0.0) and np.all(frames.retraction <= walker.telescope_retraction)
    # Rigid legs would scuff in mid-swing (the reason for the telescope) and the swing leg retracts there.
    rigid = walker.params.r * (np.cos(q[:, 0]) - np.cos(q[:, 1]))
    assert rigid.min() < 0.0
    assert frames.retraction.max() > 0.04
    # Zero retraction at lift-off and touch-down.
    for rec in run.steps:
        assert replay.swing_retraction(walker, rec.q_start, 0.0, 0.05)[0] < 1e-9
        assert replay.swing_retraction(walker, rec.q_pre, 1.0, 0.05)[0] < 1e-9


def test_bad_inputs_are_rejected(walker, run):
    tr = run.trajectory
    empty = lcw.Trajectory(
        *(np.asarray(getattr(tr, n))[:0] for n in ("t", "q", "dq", "u", "force", "step", "stance_foot_x"))
    )
    with pytest.raises(ValueError, match="no trajectory samples"):
        replay.replay_frames(walker, empty, [])
    with pytest.raises(ValueError, match="fps"):
        replay.ReplayOptions(fps=0.0)
    with pytest.raises(ValueError, match="clearance"):
        replay.ReplayOptions(clearance=-0.01)


# ---------------------------------------------------------------------------------------------- html
def _commands(html_text: str) -> list[dict]:
    blobs = re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", html_text)
    return [umsgpack.unpackb(base64.b64decode(b)) for b in blobs]


def test_html_is_self_contained_and_animates_the_whole_run(html, run):
    text = html.read_text(encoding="utf-8")
    assert html.stat().st_size < 5_000_000
    # Nothing to fetch from the network: no external scripts, styles or images.
    assert not re.search(r"""<(script|link|img)[^>]+(src|href)\s*=\s*["']?https?:""", text, re.IGNORECASE)
    assert "<title>lcw replay</title>" in text and f"{len(run.steps)} steps in" in text
    cmds = _commands(text)
    anims = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anims) == 1 and anims[0]["options"]["play"]
    clips = {a["path"]: a["clip"] for a in anims[0]["animations"]}
    for leg in "AB":
        for seg in ("lower", "upper"):
            assert f"/meshcat/lcw/world/walker/leg_{leg}/{seg}" in clips
    # Real speed: the clip lasts as long as the simulated run.
    clip = clips["/meshcat/lcw/world/walker/leg_A/lower"]
    last_key = max(k["time"] for tr in clip["tracks"] for k in tr["keys"])
    assert last_key / clip["fps"] == pytest.approx(run.trajectory.t[-1] - run.trajectory.t[0], abs=1e-9)
    # Leg A's foot (world x = animated node x + animated world offset) ends where the run says.
    world = clips["/meshcat/lcw/world"]
    pos = {tr["name"]: tr["keys"] for tr in clip["tracks"]}[".position"]
    off = {tr["name"]: tr["keys"] for tr in world["tracks"]}[".position"]
    last = run.steps[-1]
    foot_a_end = (
        last.stance_foot_x if (len(run.steps) - 1) % 2 == 0 else last.stance_foot_x + last.step_length
    )
    assert pos[-1]["value"][0] == pytest.approx(foot_a_end, abs=1e-9)
    assert off[-1]["value"][0] < off[0]["value"][0] - 1.0  # the camera followed the walker forward
    geometry = [c for c in cmds if c["type"] == "set_object" and "/walker/" in c["path"]]
    assert len(geometry) == 11  # every URDF visual


# ---------------------------------------------------------------------------------------------- browser
def _classify(img: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    r, g, b = (img[..., i].astype(float) for i in range(3))
    red = (r > 90) & (r > 2.2 * g) & (r > 2.2 * b)
    blue = (b > 90) & (b > 1.6 * g) & (b > 2.5 * r)
    return red, blue


@pytest.mark.skipif(
    browser.find_chromium() is None, reason="headless Chromium not installed (apt-get install chromium)"
)
def test_browser_screenshot_shows_the_walker(html, run, tmp_path):
    from PIL import Image

    duration_ms = 1000.0 * (run.trajectory.t[-1] - run.trajectory.t[0])
    # Past the end of the animation: the viewer holds the last frame, the last impact (legs spread).
    png = browser.screenshot(html, tmp_path / "shot.png", virtual_time_ms=int(duration_ms) + 3000)
    with Image.open(png) as im:
        assert im.format == "PNG" and im.size == (1024, 768)
        img = np.asarray(im.convert("RGB"))
    grey = img.astype(float).mean(axis=2)
    assert grey.std() > 10.0, "screenshot is blank"
    assert len(np.unique(img.reshape(-1, 3), axis=0)) > 200, "screenshot has almost no colours"
    red, blue = _classify(img)
    assert red.sum() > 1500, f"leg A (red) covers only {red.sum()} px"
    assert blue.sum() > 1500, f"leg B (blue) covers only {blue.sum()} px"
    ys, xs = np.nonzero(red | blue)
    assert 0.25 * 1024 < xs.mean() < 0.75 * 1024, "the camera does not keep the walker in view"
    # Walking direction +x is to the right: at the last impact the leg that swung is ahead.
    swing_leg = "B" if (len(run.steps) - 1) % 2 == 0 else "A"
    x_red, x_blue = np.nonzero(red)[1].mean(), np.nonzero(blue)[1].mean()
    assert (x_blue > x_red) if swing_leg == "B" else (x_red > x_blue)


FAKE_CHROMIUM = textwrap.dedent(
    """\
    #!{python}
    # Stands in for Chromium: hangs (with a child process) on the first HANG calls, then writes a PNG.
    import pathlib, subprocess, sys, time
    count = pathlib.Path({count!r})
    n = int(count.read_text()) + 1 if count.exists() else 1
    count.write_text(str(n))
    if n <= {hang}:
        child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(600)"])
        pathlib.Path({pids!r}).open("a").write(f"{{child.pid}}\\n")
        time.sleep(600)
    shot = next(a.split("=", 1)[1] for a in sys.argv if a.startswith("--screenshot="))
    pathlib.Path(shot).write_bytes(b"\\x89PNG fake")
    """
)


def _fake_chromium(tmp_path, hang: int) -> tuple[str, object, object]:
    count, pids = tmp_path / "calls", tmp_path / "pids"
    exe = tmp_path / "fake-chromium"
    exe.write_text(FAKE_CHROMIUM.format(python=sys.executable, count=str(count), pids=str(pids), hang=hang))
    exe.chmod(0o755)
    return str(exe), count, pids


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    return True


def test_screenshot_retries_a_hung_chromium_and_kills_its_process_group(html, tmp_path):
    exe, count, pids = _fake_chromium(tmp_path, hang=1)
    png = browser.screenshot(html, tmp_path / "shot.png", chromium=exe, timeout_s=3.0, attempts=2)
    assert png.read_bytes() == b"\x89PNG fake"
    assert count.read_text() == "2"
    (child,) = (int(p) for p in pids.read_text().split())
    deadline = time.monotonic() + 5.0
    while _alive(child) and time.monotonic() < deadline:  # SIGKILL is asynchronous
        time.sleep(0.05)
    assert not _alive(child), "the hung attempt's child process survived"


def test_screenshot_reports_every_hung_attempt(html, tmp_path):
    exe, count, _ = _fake_chromium(tmp_path, hang=5)
    with pytest.raises(
        RuntimeError, match=r"2 attempt\(s\).*attempt 1: hung, killed after 1 s.*attempt 2: hung"
    ):
        browser.screenshot(html, tmp_path / "shot.png", chromium=exe, timeout_s=1.0, attempts=2)
    assert count.read_text() == "2"
    assert not (tmp_path / "shot.png").exists()


@pytest.mark.parametrize("kwargs", [{"attempts": 0}, {"timeout_s": 0.0}])
def test_screenshot_rejects_bad_arguments(html, tmp_path, kwargs):
    with pytest.raises(ValueError, match="attempts|timeout_s"):
        browser.screenshot(html, tmp_path / "shot.png", chromium="unused", **kwargs)


# ---------------------------------------------------------------------------------------------- live
LIVE_SCRIPT = textwrap.dedent(
    """
    import numpy as np, lcw
    from lcw.visualization import browser, replay
    w = lcw.load_walker()
    def u(t, q, dq):
        u2 = -40.0 * (q[1] + 0.45) - 10.0 * dq[1]
        torso = -300.0 * (q[2] - 0.1) - 40.0 * dq[2]
        return np.array([-u2 - torso, u2])
    res = lcw.simulate(w, lcw.FunctionController(u), [-0.35, 0.35, 0.1], [1.5, -1.0, 0.0], 1)
    replay.serve_replay(res, w)
    """
)


def _ignore_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # as a shell starts a background job


@pytest.mark.parametrize(
    ("stop", "start"),
    [(signal.SIGINT, None), (signal.SIGTERM, None), (signal.SIGINT, _ignore_sigint)],
    ids=["ctrl-c", "sigterm", "ctrl-c-in-background-job"],
)
def test_live_server_serves_until_interrupted(stop, start):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-c", LIVE_SCRIPT],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        preexec_fn=start,
    )
    try:
        url = None
        for line in proc.stdout:
            m = re.search(r"MeshCat replay at (\S+)", line)
            if m:
                url = m.group(1)
                break
        assert url is not None, proc.stderr.read()
        with urllib.request.urlopen(url, timeout=10) as resp:
            assert resp.status == 200 and b"meshcat" in resp.read().lower()
        proc.send_signal(stop)
        code = proc.wait(timeout=20)
        assert code == 0, f"exit {code} after {stop.name}: {proc.stderr.read()[-2000:]}"
        with pytest.raises(OSError):  # the server is gone
            urllib.request.urlopen(url, timeout=2)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()


class _Node:
    """A stand-in for a MeshCat node: records the objects and transforms set under it."""

    def __init__(self, scene: dict, path: str = "") -> None:
        self.scene, self.path = scene, path

    def __getitem__(self, name: str) -> _Node:
        return _Node(self.scene, f"{self.path}/{name}")

    def set_object(self, geometry, material) -> None:
        self.scene.setdefault(self.path, {})["box"] = geometry

    def set_transform(self, matrix) -> None:
        self.scene.setdefault(self.path, {})["at"] = np.asarray(matrix)


def test_the_replay_stands_on_the_blocks(walker):
    from lcw.model.ground import step_edges
    from lcw.visualization.ground_view import draw_ground

    ground = step_edges([(0.3, -0.02), (0.55, 0.05)])

    def u(t, q, dq):
        u2 = -40.0 * (q[1] + 0.45) - 10.0 * dq[1]
        torso = -300.0 * (q[2] - 0.1) - 40.0 * dq[2]
        return np.array([-u2 - torso, u2])

    res = lcw.simulate(
        walker,
        lcw.FunctionController(u),
        [-0.35, 0.35, 0.1],
        [1.5, -1.0, 0.0],
        2,
        lcw.SimulationOptions(ground=ground),
    )
    # it lands on the higher block
    assert res.ok and [s.stance_foot_y for s in res.steps] == [0.0, ground.heights[2]]
    frames = replay.replay_frames(walker, res.trajectory, res.steps, ground=ground)
    for k in range(len(res.steps)):
        stance = _foot(frames, "A" if k % 2 == 0 else "B")[frames.step == k]
        np.testing.assert_allclose(stance[:, 1], res.steps[k].stance_foot_y, atol=1e-12)
    scene: dict = {}
    draw_ground(_Node(scene), ground, (-1.0, 2.0), 0.5, (-2.0, 6.0))
    tiles = [v for k, v in scene.items() if "/tile" in k]
    for tile in tiles:  # each piece on one block, its top at the block's height
        width, _, height = tile["box"].lengths
        x, z = tile["at"][0, 3], tile["at"][2, 3]
        assert z + height / 2 == pytest.approx(ground.height_at(x), abs=1e-12)
        assert not any(x - width / 2 < e < x + width / 2 for e in ground.edges)
    assert sum(t["box"].lengths[0] for t in tiles) == pytest.approx(3.0)
