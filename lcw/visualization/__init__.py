"""Looking at a walk: the MeshCat replay (:mod:`lcw.visualization.replay`, screenshots by
:mod:`lcw.visualization.browser`), the paper's figures (:mod:`lcw.visualization.figures`) and the analyses'
(:mod:`lcw.visualization.analysis_figures`, :mod:`lcw.visualization.metastability_figures`).
:func:`render_run` writes them all for one run of ``scripts/walk.py``; :func:`render` does the same from
explicit arguments.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from lcw.analysis.section import torso_error
from lcw.model import Walker
from lcw.model.ground import Ground
from lcw.sim import SimulationResult, Trajectory
from lcw.visualization.analysis_figures import (
    comparison_figure,
    plot_basin,
    plot_gait_family,
    push_bars,
    push_example,
)
from lcw.visualization.browser import find_chromium, screenshot
from lcw.visualization.figures import (
    contact_history,
    convergence_history,
    ground_profile,
    joint_trajectories,
    phase_portrait,
    save_figure,
    speed_history,
    torque_history,
    torso_errors_from_steps,
)
from lcw.visualization.geometry import walker_geometry
from lcw.visualization.metastability_figures import MfptSeries, plot_mfpt
from lcw.visualization.replay import (
    ReplayFrames,
    ReplayOptions,
    replay_frames,
    serve_replay,
    swing_retraction,
    write_replay,
)
from lcw.visualization.speed_track import SpeedTrack

OUTPUT_FILES = {
    "replay": "replay.html",
    "phase_portrait": "phase_portrait.png",
    "joints": "joints.png",
    "torques": "torques.png",
    "contact": "contact.png",
    "convergence": "convergence.png",
    "speed": "speed.png",
    "ground": "ground.png",
}
"""Keys of :func:`render`'s result and the file each one is written to in the output directory."""


def _prepare_out_dir(out_dir: Path) -> Path:
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OSError(f"cannot create the output directory {out}: {exc.strerror or exc}") from exc
    if not out.is_dir() or not os.access(out, os.W_OK | os.X_OK):
        raise OSError(f"the output directory {out} is not a writable directory")
    return out


def render(
    result: SimulationResult,
    walker: Walker,
    out_dir: Path,
    *,
    u_max: float,
    mu: float,
    designed_cycle: Trajectory | None = None,
    torso_target: Sequence[float] | None = None,
    torso_errors: np.ndarray | Sequence[float] | None = None,
    tolerance: float | None = None,
    target_speeds: Sequence[float] | None = None,
    planned_speeds: Sequence[float] | None = None,
    replay_note: str | None = None,
    speed_track: SpeedTrack | None = None,
    live: bool = False,
    options: ReplayOptions | None = None,
    ground: Ground | None = None,
) -> dict[str, Path]:
    """Write the replay and the figures of one run into ``out_dir`` and return their paths.

    ``target_speeds`` and ``planned_speeds`` (m/s per step) go into the speed figure, ``replay_note`` (e.g. a
    speed command) into the replay's caption, ``speed_track`` (each step's commanded speed) into the replay's
    scene as a bar per step (:class:`SpeedTrack`). ``ground`` (:class:`lcw.model.ground.Ground`, default
    level) is drawn in the replay and the ground figure.

    ``torso_errors`` (after each impact) default to those against ``torso_target``; without either the
    convergence figure is skipped. With ``live`` the MeshCat server is started after the files are written,
    its URL printed, and the run played there until Ctrl-C.
    """
    out = _prepare_out_dir(out_dir)
    traj, steps = result.trajectory, result.steps
    if np.asarray(traj.t).size < 2:
        raise ValueError(
            f"the run has {np.asarray(traj.t).size} trajectory samples: nothing to show ({result.message})"
        )
    if torso_errors is None and torso_target is not None and steps:
        torso_errors = torso_errors_from_steps(steps, torso_target)
    paths: dict[str, Path] = {}
    figures = {
        "phase_portrait": lambda: phase_portrait(
            traj, steps, designed_cycle=designed_cycle, torso_target=torso_target
        ),
        "joints": lambda: joint_trajectories(traj, steps),
        "torques": lambda: torque_history(traj, steps, u_max),
        "contact": lambda: contact_history(traj, steps, mu),
        "ground": lambda: ground_profile(traj, steps, ground, walker.params.r),
    }
    if steps:
        figures["speed"] = lambda: speed_history(steps, target_speeds, planned_speeds)
    initial = None
    if steps and torso_target is not None:
        initial = torso_error(steps[0].q_start, steps[0].dq_start, torso_target)
    if torso_errors is not None and len(torso_errors) > 0:
        figures["convergence"] = lambda: convergence_history(torso_errors, tolerance, initial)
    for key, make in figures.items():
        paths[key] = save_figure(make(), out / OUTPUT_FILES[key])
    html = out / OUTPUT_FILES["replay"]
    if live:
        paths["replay"] = html
        serve_replay(
            result, walker, options, html_path=html, note=replay_note, speeds=speed_track, ground=ground
        )
    else:
        paths["replay"] = write_replay(
            result, walker, html, options, note=replay_note, speeds=speed_track, ground=ground
        )
    return {key: paths[key] for key in OUTPUT_FILES if key in paths}


REQUIRED_REPORT_ATTRIBUTES = ("result", "walker", "u_max", "mu")
"""What :func:`render_run` reads from a report (:class:`lcw.walks.WalkReport`)."""
OPTIONAL_REPORT_ATTRIBUTES = (
    "designed_cycle",
    "torso_target",
    "torso_errors",
    "tolerance",
    "target_speeds",
    "planned_speeds",
    "replay_note",
    "speed_track",
    "ground",
)
"""What :func:`render_run` reads from a report if it is there."""


def _report_attribute(report: Any, name: str, required: bool) -> Any:
    if hasattr(report, name):
        return getattr(report, name)
    if required:
        raise AttributeError(
            f"render_run: the report ({type(report).__name__}) has no attribute {name!r}; it needs "
            f"{', '.join(REQUIRED_REPORT_ATTRIBUTES)} "
            f"(and optionally {', '.join(OPTIONAL_REPORT_ATTRIBUTES)})"
        )
    return None


def render_run(report: Any, out_dir: Path, *, live: bool = False) -> dict[str, Path]:
    """Write everything a person looks at after ``scripts/walk.py`` into ``out_dir``; return the paths.

    ``report`` is the controller's run report; read from it: ``result`` (SimulationResult), ``walker``,
    ``u_max`` (N m), ``mu``, and if present ``designed_cycle`` (one-period Trajectory), ``torso_target``
    ((q3^f, dq3^f) just after impact), ``torso_errors`` (after each impact), ``tolerance``, ``target_speeds``,
    ``planned_speeds`` (per step, m/s), ``replay_note`` (a line for the replay's caption), ``speed_track``
    (the speed bars of the replay's scene, :class:`SpeedTrack`) and ``ground`` (the ground walked on).
    Files (keys of the returned dict): see :data:`OUTPUT_FILES`.
    """
    req = {n: _report_attribute(report, n, True) for n in REQUIRED_REPORT_ATTRIBUTES}
    opt = {n: _report_attribute(report, n, False) for n in OPTIONAL_REPORT_ATTRIBUTES}
    return render(req.pop("result"), req.pop("walker"), out_dir, **req, **opt, live=live)


__all__ = [
    "OPTIONAL_REPORT_ATTRIBUTES",
    "OUTPUT_FILES",
    "REQUIRED_REPORT_ATTRIBUTES",
    "ReplayFrames",
    "ReplayOptions",
    "SpeedTrack",
    "comparison_figure",
    "contact_history",
    "convergence_history",
    "find_chromium",
    "ground_profile",
    "joint_trajectories",
    "MfptSeries",
    "phase_portrait",
    "plot_mfpt",
    "plot_basin",
    "plot_gait_family",
    "push_bars",
    "push_example",
    "render",
    "render_run",
    "replay_frames",
    "save_figure",
    "screenshot",
    "speed_history",
    "serve_replay",
    "swing_retraction",
    "torque_history",
    "torso_errors_from_steps",
    "walker_geometry",
    "write_replay",
]
