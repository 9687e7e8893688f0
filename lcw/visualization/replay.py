"""MeshCat replay of a simulated walk: a self-contained HTML animation, or a live MeshCat server.

What is shown
-------------
- The walker of ``robots/threelink.urdf`` with its own visual geometry (cylinders and spheres with their
  URDF colours), from ``pin.buildGeomFromUrdf`` on :attr:`lcw.model.Walker.full_model`.
- The two *physical* legs in distinct colours across impacts. In the model the stance leg is always the
  tree's "stance" chain and the swing leg its "swing" chain; the relabeling of eq. (8) swaps the roles of
  the physical legs at every impact. Physical leg A (the URDF's red leg) is the stance leg on even steps,
  leg B (blue) on odd steps, so each frame the placements of the two chains are assigned to the two
  physical-leg node groups according to the parity of the step.
- The swing leg shortening through mid-swing by its telescope joint: the paper's telescopic-leg
  assumption (the swing foot does not scuff), with the retraction of
  :func:`lcw.model.telescope.swing_retraction`, zero at lift-off and at touch-down.
- The ground (a long thin box of alternating tiles, 0.5 m each, so that progress is visible) and the
  walker moving forward in the world: the stance foot is at ``trajectory.stance_foot_x`` (and at the
  height ``trajectory.stance_foot_y``). A ground of blocks (:class:`lcw.model.ground.Ground`) is drawn as
  its blocks, each tile cut at the blocks' edges and topped at its block's height, so that the faces show.

MeshCat's orbit camera always looks at the scene origin, so to keep the walker in view the whole world
(ground and walker) is translated by minus a smoothed hip position (and stance foot height): the camera
follows the walker, and the walker moves over the tiles. The planar model lives in MeshCat's x-z plane (z
up); the camera looks along +y, so +x (the walking direction) points to the right of the screen.

The animation plays at real speed (keyframe k at time k / fps of the simulation clock).
"""

from __future__ import annotations

import contextlib
import io
import math
import signal
import threading
import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from html import escape
from pathlib import Path

import meshcat
import meshcat.animation
import meshcat.geometry as mg
import numpy as np
import pinocchio as pin

from lcw.model import Walker
from lcw.model.ground import Ground
from lcw.model.telescope import swing_retraction
from lcw.sim import SimulationResult, StepRecord, Trajectory
from lcw.visualization.geometry import Part, WalkerGeometry, body_name, walker_geometry
from lcw.visualization.ground_view import draw_ground
from lcw.visualization.speed_track import SpeedTrack, draw_speed_track, legend

ROOT = "lcw"
"""MeshCat path of everything the replay draws (under the viewer's /meshcat root)."""


@dataclass(frozen=True)
class ReplayOptions:
    """Settings of the replay.

    Attributes:
        fps: animation frame rate (frames per simulated second, Hz), in (0, 120].
        clearance: peak swing-foot clearance over the ground in mid-swing (m), in [0, 0.2]; the telescope
            retraction keeps the swing foot at least ``clearance * sin(pi s)`` above the ground, s the
            step phase in [0, 1].
        camera_distance: distance of the camera from the walker's plane (m), in [0.5, 50].
        camera_elevation: height of the camera above the centre of view (m), in [-5, 5].
        view_height: height of the centre of view above the ground (m), in [0, 5].
        follow_window: length (s) of the moving average of the hip position that the camera follows, > 0.
        ground_margin: ground length beyond the walker's range on each side (m), >= 0.
        tile_length: length of one ground tile (m), > 0.
        leg_spacing: lateral distance between the two legs in the picture (m), in [0, 0.3]: the planar
            model has none, but legs drawn side by side (leg A nearer the camera) do not pierce each
            other when they cross in mid-swing.
    """

    fps: float = 30.0
    clearance: float = 0.05
    camera_distance: float = 2.1
    camera_elevation: float = 0.35
    view_height: float = 0.75
    follow_window: float = 1.0
    ground_margin: float = 8.0
    tile_length: float = 0.5
    leg_spacing: float = 0.1

    def __post_init__(self) -> None:
        ranges = {
            "fps": (self.fps, 0.0, 120.0, "Hz"),
            "clearance": (self.clearance, 0.0, 0.2, "m"),
            "camera_distance": (self.camera_distance, 0.5, 50.0, "m"),
            "camera_elevation": (self.camera_elevation, -5.0, 5.0, "m"),
            "view_height": (self.view_height, 0.0, 5.0, "m"),
            "follow_window": (self.follow_window, 0.0, 60.0, "s"),
            "ground_margin": (self.ground_margin, 0.0, 100.0, "m"),
            "tile_length": (self.tile_length, 0.0, 10.0, "m"),
            "leg_spacing": (self.leg_spacing, 0.0, 0.3, "m"),
        }
        for name, (value, lo, hi, unit) in ranges.items():
            strict_lo = name in ("fps", "follow_window", "tile_length")
            ok = math.isfinite(value) and (value > lo if strict_lo else value >= lo) and value <= hi
            if not ok:
                bracket = "(" if strict_lo else "["
                raise ValueError(f"ReplayOptions.{name} = {value} {unit} outside {bracket}{lo}, {hi}] {unit}")


# ---------------------------------------------------------------------------------------------- geometry
def step_phase(trajectory: Trajectory, steps: Sequence[StepRecord]) -> np.ndarray:
    """Phase s in [0, 1] of every trajectory sample within its step: (t - t_start) / duration.

    A last step that did not end in an impact (a fall) is normalized by the time it lasted.
    """
    t = np.asarray(trajectory.t, dtype=float)
    k = np.asarray(trajectory.step, dtype=int)
    s = np.zeros_like(t)
    for idx in np.unique(k):
        rows = k == idx
        if idx < len(steps):
            t0, dur = steps[idx].t_start, steps[idx].duration
        else:
            t0, dur = float(t[rows].min()), float(t[rows].max() - t[rows].min())
        s[rows] = np.clip((t[rows] - t0) / dur, 0.0, 1.0) if dur > 0 else 0.0
    return s


@dataclass
class ReplayFrames:
    """The animation, frame by frame (n frames at the replay's fps).

    Attributes:
        t: frame times (s), from the first to the last sample of the run.
        sample: index of the trajectory sample shown in each frame (the last one at or before t).
        step: step index of each frame. retraction: swing-telescope retraction (m): the trajectory's own
            (an engine that moves the telescopes), else :func:`lcw.model.telescope.swing_retraction`.
        hip_x: world x of the hip (m). camera_x: the smoothed hip x that the camera follows (m).
        camera_z: the smoothed stance foot height that the camera follows (m).
        transforms: for each animated node (relative path under :data:`ROOT`), its world placements,
            shape (n, 4, 4): ``walker/leg_A/lower`` etc. (physical legs) and ``walker/body/<link>``.
    """

    t: np.ndarray
    sample: np.ndarray
    step: np.ndarray
    retraction: np.ndarray
    hip_x: np.ndarray
    camera_x: np.ndarray
    transforms: dict[str, np.ndarray]
    camera_z: np.ndarray | None = None


def _check_trajectory(trajectory: Trajectory) -> None:
    t = np.asarray(trajectory.t, dtype=float)
    if t.ndim != 1 or t.size == 0:
        raise ValueError(
            "the run has no trajectory samples: nothing to replay (did the simulation take any step?)"
        )
    n = t.size
    for name, width in (("q", 3), ("step", None), ("stance_foot_x", None)):
        arr = np.asarray(getattr(trajectory, name))
        shape = (n, width) if width else (n,)
        if arr.shape != shape:
            raise ValueError(
                f"trajectory.{name} has shape {arr.shape}, expected {shape} (one row per sample)"
            )
    # Sample times may step back by roundoff (1e-14 s) where a segment's end meets a sample time.
    if not (np.all(np.isfinite(t)) and np.all(np.diff(t) >= -1e-9)):
        raise ValueError("trajectory.t must be finite and non-decreasing (s)")


def replay_frames(
    walker: Walker,
    trajectory: Trajectory,
    steps: Sequence[StepRecord],
    options: ReplayOptions | None = None,
    geometry: WalkerGeometry | None = None,
    ground: Ground | None = None,
) -> ReplayFrames:
    """Sample the run at ``options.fps`` and compute every node's placement in each frame (the rigid swing
    leg's retraction over ``ground``, level by default)."""
    opts = options or ReplayOptions()
    _check_trajectory(trajectory)
    geo = geometry or walker_geometry(walker)
    t_all = np.asarray(trajectory.t, dtype=float)
    n_frames = int(math.floor((t_all[-1] - t_all[0]) * opts.fps + 1e-9)) + 1
    t = t_all[0] + np.arange(n_frames) / opts.fps
    sample = np.clip(np.searchsorted(t_all, t, side="right") - 1, 0, t_all.size - 1)
    if sample[-1] != t_all.size - 1:  # always end on the last state of the run
        t = np.append(t, t_all[-1])
        sample = np.append(sample, t_all.size - 1)
    q = np.asarray(trajectory.q, dtype=float)[sample]
    step = np.asarray(trajectory.step, dtype=int)[sample]
    foot_x = np.asarray(trajectory.stance_foot_x, dtype=float)[sample]
    foot_y = trajectory.stance_foot_heights[sample]
    r = walker.params.r
    if trajectory.retraction is None:  # rigid legs: the retraction of the telescopic-leg assumption
        rho_stance = np.zeros(q.shape[0])
        under = None
        if ground is not None and not ground.level:
            swing_x = foot_x + r * (np.sin(q[:, 0]) - np.sin(q[:, 1]))
            under = np.array([ground.height_at(x) for x in swing_x]) - foot_y
        rho = swing_retraction(walker, q, step_phase(trajectory, steps)[sample], opts.clearance, under)
    else:  # the telescopes as the engine moved them
        moved = np.clip(
            np.asarray(trajectory.retraction, dtype=float)[sample], 0.0, walker.telescope_retraction
        )
        rho_stance, rho = moved[:, 0], moved[:, 1]

    model = walker.full_model
    data = model.createData()
    n = t.size
    transforms: dict[str, np.ndarray] = {}
    seg_nodes = [(f"walker/leg_{leg}/{name}", leg, js, jw) for name, js, jw in geo.segments for leg in "AB"]
    for path, *_ in seg_nodes:
        transforms[path] = np.empty((n, 4, 4))
    body_nodes = [(f"walker/body/{body_name(geo, j)}", j) for j in geo.body_parts]
    for path, _ in body_nodes:
        transforms[path] = np.empty((n, 4, 4))
    # Leg A nearer the camera (which looks along +y from negative y).
    lateral = {"A": -opts.leg_spacing / 2, "B": opts.leg_spacing / 2}
    for f in range(n):
        qf = walker.full_configuration(
            q[f], (foot_x[f], float(foot_y[f])), (float(rho_stance[f]), float(rho[f]))
        )
        pin.forwardKinematics(model, data, qf)
        a_is_stance = step[f] % 2 == 0
        for path, leg, js, jw in seg_nodes:
            joint = js if (leg == "A") == a_is_stance else jw
            transforms[path][f] = data.oMi[joint].homogeneous
            transforms[path][f, 1, 3] += lateral[leg]
        for path, j in body_nodes:
            transforms[path][f] = data.oMi[j].homogeneous
    hip_x = foot_x + r * np.sin(q[:, 0])
    return ReplayFrames(
        t,
        sample,
        step,
        rho,
        hip_x,
        _moving_average(t, hip_x, opts.follow_window),
        transforms,
        _moving_average(t, foot_y, opts.follow_window),
    )


def _moving_average(t: np.ndarray, x: np.ndarray, window: float) -> np.ndarray:
    """Centred moving average of x(t) over ``window`` seconds (shrinking at the ends of the run)."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    lo = np.searchsorted(t, t - window / 2, side="left")
    hi = np.searchsorted(t, t + window / 2, side="right")
    return (c[hi] - c[lo]) / np.maximum(hi - lo, 1)


# ---------------------------------------------------------------------------------------------- scene
def _material(colour: int) -> mg.Material:
    return mg.MeshLambertMaterial(color=colour)


def build_scene(
    vis: meshcat.Visualizer,
    walker: Walker,
    frames: ReplayFrames,
    options: ReplayOptions | None = None,
    geometry: WalkerGeometry | None = None,
    *,
    play: bool = True,
    speeds: tuple[SpeedTrack, Sequence[StepRecord]] | None = None,
    ground: Ground | None = None,
) -> None:
    """Draw the ground (``ground``'s blocks; level by default) and the walker in ``vis`` and load the
    animation of ``frames`` (real speed); with ``speeds`` = (track, the run's steps) also each step's speed
    (:mod:`lcw.visualization.speed_track`)."""
    opts = options or ReplayOptions()
    geo = geometry or walker_geometry(walker)
    root = vis[ROOT]
    root.delete()
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    vis["/Background"].set_property("visible", False)  # transparent canvas over the page's white
    # Camera: MeshCat's camera node is rotated so that its local (x, y, z) is world (x, -z, y).
    eye_world = (0.0, -opts.camera_distance, opts.camera_elevation)
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", [eye_world[0], eye_world[2], -eye_world[1]]
    )

    world = root["world"]
    # Ground: tiles of alternating shade along x (cut at the blocks' edges and topped at their heights).
    x_lo = float(min(frames.hip_x.min(), frames.camera_x.min())) - opts.ground_margin
    x_hi = float(max(frames.hip_x.max(), frames.camera_x.max())) + opts.ground_margin
    # Across the view: from just in front of the camera to well behind the walker (a far horizon).
    draw_ground(world["ground"], ground, (x_lo, x_hi), opts.tile_length, (-opts.camera_distance - 0.5, 6.0))

    # Walker: one node per animated joint frame, the visuals as its children.
    def add_parts(path: str, parts: list[Part]) -> None:
        for p in parts:
            node = world[path][f"{geo.model.geometryObjects[p.index].name}"]
            node.set_object(p.geometry, _material(p.colour))
            node.set_transform(p.local)

    for name, _, _ in geo.segments:
        parts_a, parts_b = geo.leg_parts[name]
        add_parts(f"walker/leg_A/{name}", parts_a)
        add_parts(f"walker/leg_B/{name}", parts_b)
    for j, parts in geo.body_parts.items():
        add_parts(f"walker/body/{body_name(geo, j)}", parts)

    camera_z = np.zeros(len(frames.camera_x)) if frames.camera_z is None else frames.camera_z
    offsets = [
        _translation((-cx, 0.0, -opts.view_height - cz))
        for cx, cz in zip(frames.camera_x, camera_z, strict=True)
    ]
    world.set_transform(offsets[0])
    for path, mats in frames.transforms.items():
        world[path].set_transform(mats[0])
    anim = meshcat.animation.Animation(default_framerate=opts.fps)
    for f, tf in enumerate(frames.t):
        # Keyframe times are in frames of the clip's fps: frame (t - t0) * fps plays at real speed.
        with anim.at_frame(vis, float((tf - frames.t[0]) * opts.fps)) as frame:
            frame[f"{ROOT}/world"].set_transform(offsets[f])
            for path, mats in frames.transforms.items():
                frame[f"{ROOT}/world/{path}"].set_transform(mats[f])
    if speeds is not None:
        draw_speed_track(
            vis, world, f"{ROOT}/world", speeds[0], speeds[1], anim, float(frames.t[0]), opts.fps
        )
    vis.set_animation(anim, play=play, repetitions=1)


def _translation(p: tuple[float, float, float]) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = p
    return T


# ---------------------------------------------------------------------------------------------- outputs
class _Server:
    """A MeshCat server subprocess (started by ``meshcat.Visualizer()``), stopped on exit."""

    def __init__(self, quiet: bool = True) -> None:
        # meshcat prints its URL on start; that is noise when only the static HTML is wanted.
        with contextlib.redirect_stdout(io.StringIO()) if quiet else contextlib.nullcontext():
            self.vis = meshcat.Visualizer()

    def __enter__(self) -> meshcat.Visualizer:
        return self.vis

    def __exit__(self, *exc: object) -> None:
        window = self.vis.window
        window.zmq_socket.close(linger=0)
        proc = getattr(window, "server_proc", None)
        if proc is not None and proc.poll() is None:
            proc.kill()
            proc.wait()


def _frames_for(
    result: SimulationResult, walker: Walker, options: ReplayOptions, ground: Ground | None = None
) -> tuple[ReplayFrames, WalkerGeometry]:
    geo = walker_geometry(walker)
    return replay_frames(walker, result.trajectory, result.steps, options, geo, ground), geo


def write_replay(
    result: SimulationResult,
    walker: Walker,
    path: Path,
    options: ReplayOptions | None = None,
    note: str | None = None,
    speeds: SpeedTrack | None = None,
    ground: Ground | None = None,
) -> Path:
    """Write ``path`` (replay.html): MeshCat's static HTML of the animated run, viewable offline.

    The file embeds the MeshCat viewer (three.js) and the scene; it needs no network and no server.
    ``note``: one more line for the caption (e.g. the speed command); ``speeds``: each step's speed drawn in
    the scene (:class:`lcw.visualization.SpeedTrack`); ``ground``: the ground walked on (default level).
    """
    opts = options or ReplayOptions()
    frames, geo = _frames_for(result, walker, opts, ground)
    path = Path(path)
    with _Server() as vis:
        build_scene(vis, walker, frames, opts, geo, speeds=_track(result, speeds), ground=ground)
        html = vis.static_html()
    path.write_text(with_caption(html, caption(result, note, speeds)), encoding="utf-8")
    return path


def _track(result: SimulationResult, speeds: SpeedTrack | None) -> tuple[SpeedTrack, list[StepRecord]] | None:
    return None if speeds is None else (speeds, list(result.steps))


def caption(result: SimulationResult, note: str | None = None, speeds: SpeedTrack | None = None) -> str:
    """One line about the run for the replay page: steps, time, distance, speed, outcome, colours (and
    ``note``, and what the speed bars of ``speeds`` mean)."""
    parts = [
        f"{len(result.steps)} steps in {result.duration:.2f} s",
        f"{result.distance:.2f} m at {result.average_speed:.3f} m/s",
        f"status: {result.status}",
        "red = leg A (stance on even steps), blue = leg B",
        "real speed; Open Controls > Animations to play again or scrub",
    ]
    return " | ".join(parts + ([note] if note else []) + ([legend(speeds)] if speeds is not None else []))


def with_caption(html: str, text: str) -> str:
    """MeshCat's static HTML with a page title and a small caption box (plain text, neutral colours)."""
    box = (
        '<div id="lcw-caption" style="position:fixed;left:8px;top:8px;z-index:10;padding:4px 8px;'
        "background:rgba(255,255,255,0.85);color:#222;font:13px sans-serif;border-radius:4px;"
        f'max-width:70vw">lcw replay: {escape(text)}</div>'
    )
    html = html.replace("<title>MeshCat</title>", "<title>lcw replay</title>", 1)
    return html.replace("<body>", "<body>" + box, 1)


def serve_replay(
    result: SimulationResult,
    walker: Walker,
    options: ReplayOptions | None = None,
    *,
    html_path: Path | None = None,
    note: str | None = None,
    speeds: SpeedTrack | None = None,
    ground: Ground | None = None,
) -> None:
    """Start a MeshCat server, print its URL, play the run there (on ``ground``, default level) and serve
    until Ctrl-C.

    If ``html_path`` is given, the static replay is written there too (from the same scene). SIGTERM
    stops it like Ctrl-C (in the main thread), so that the server subprocess never outlives it; Ctrl-C works
    also in a process started with SIGINT ignored (as a shell starts background jobs).
    """
    opts = options or ReplayOptions()
    frames, geo = _frames_for(result, walker, opts, ground)
    with _Server(quiet=True) as vis, _signals_as_interrupt():
        build_scene(vis, walker, frames, opts, geo, speeds=_track(result, speeds), ground=ground)
        if html_path is not None:
            Path(html_path).write_text(
                with_caption(vis.static_html(), caption(result, note, speeds)), encoding="utf-8"
            )
        try:  # from the URL on, Ctrl-C is the way out (a signal right after the print included)
            print(
                f"MeshCat replay at {vis.url()}  (the animation plays when the page opens; Ctrl-C to stop)",
                flush=True,
            )
            while True:
                time.sleep(0.5)
        except KeyboardInterrupt:
            print("stopping the MeshCat server", flush=True)


@contextlib.contextmanager
def _signals_as_interrupt() -> Iterator[None]:
    """Within the block, SIGINT and SIGTERM raise KeyboardInterrupt (main thread only; elsewhere a no-op)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    previous = {sig: signal.signal(sig, handler) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)
