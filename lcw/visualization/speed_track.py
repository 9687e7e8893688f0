"""The walking speed of each step drawn in the 3-D replay: a bar per footfall that rises as the step lands.

For a walk under a speed command the replay draws, behind the walker, at the landing foot of every step:

- a **bar** whose height is the step's measured speed (step length / step duration) times
  :attr:`SpeedTrack.scale`, coloured by the step's commanded speed (yellow at the slowest command of the run,
  dark green at the fastest: neither the red nor the blue of the legs); it rises out of the ground at the
  step's impact;
- a thin grey **plate** at the height of the commanded speed, so a bar that reaches its plate is a step at
  the commanded speed, and the bars climbing from plate to plate over the steps after a change show how the
  walker settles onto the new speed;
- a small **ground marker** of the same colour at the footfall: the ground track of foot placements, coloured
  by the command.

Measured speeds come from the simulator's step records, not from the controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import meshcat
import meshcat.animation
import meshcat.geometry as mg
import numpy as np

from lcw.errors import LcwError
from lcw.sim import StepRecord

SLOW, FAST = (0xF2, 0xD0, 0x3B), (0x1B, 0x6E, 0x3A)
"""The bar colours (RGB) of the slowest and the fastest commanded speed of the run."""
BELOW = 0.05
"""How far below the ground's top a bar waits for its step's impact (m): the ground (0.04 m thick) hides
it."""


@dataclass(frozen=True)
class SpeedTrack:
    """The per-step speeds shown in the scene (module doc).

    Attributes:
        commanded: the commanded speed of each step (m/s), finite > 0, one per step of the run.
        scale: bar height per walking speed (m per m/s), in (0, 2].
        offset: distance of the bars behind the walker's plane, away from the camera (m), in [0.1, 3].
        width: side of a bar's square section (m), in (0, 0.2].
    """

    commanded: tuple[float, ...]
    scale: float = 0.8
    offset: float = 0.45
    width: float = 0.05

    def __post_init__(self) -> None:
        if not self.commanded or not all(
            isinstance(v, (int, float)) and math.isfinite(v) and v > 0 for v in self.commanded
        ):
            raise LcwError(
                f"SpeedTrack.commanded must be speeds > 0 m/s, one per step, got {self.commanded!r}"
            )
        for name, lo, hi, low_open in (
            ("scale", 0.0, 2.0, True),
            ("offset", 0.1, 3.0, False),
            ("width", 0.0, 0.2, True),
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and (v > lo if low_open else v >= lo) and v <= hi):
                raise LcwError(
                    f"SpeedTrack.{name} must be in {'(' if low_open else '['}{lo:g}, {hi:g}] m, got {v!r}"
                )

    def colour(self, speed: float) -> int:
        """The colour (0xRRGGBB) of a commanded ``speed`` (m/s) between the run's slowest and fastest."""
        lo, hi = min(self.commanded), max(self.commanded)
        s = 0.0 if hi == lo else (speed - lo) / (hi - lo)
        r, g, b = (round(a + s * (c - a)) for a, c in zip(SLOW, FAST, strict=True))
        return (r << 16) | (g << 8) | b

    def marks(self, steps: Sequence[StepRecord]) -> list[dict]:
        """Per step: ``x`` of the landing foot (m), ``t`` of the impact (s), the ``measured`` and
        ``commanded`` speeds (m/s), the bar ``height`` and the plate ``level`` (m) and the ``colour``.
        Raises :class:`lcw.errors.LcwError` if the steps and the commanded speeds differ in number."""
        if len(steps) != len(self.commanded):
            raise LcwError(
                f"SpeedTrack has {len(self.commanded)} commanded speeds for a run of {len(steps)} steps"
            )
        out = []
        for s, v in zip(steps, self.commanded, strict=True):
            measured = s.step_length / s.duration if s.duration > 0 else 0.0
            out.append(
                {
                    "x": s.stance_foot_x + s.step_length,
                    "t": s.t_start + s.duration,
                    "measured": measured,
                    "commanded": float(v),
                    "height": measured * self.scale,
                    "level": float(v) * self.scale,
                    "colour": self.colour(float(v)),
                }
            )
        return out


def _placed(x: float, y: float, z: float) -> np.ndarray:
    T = np.eye(4)
    T[:3, 3] = (x, y, z)
    return T


def draw_speed_track(
    vis: meshcat.Visualizer,
    world: meshcat.Visualizer,
    root: str,
    track: SpeedTrack,
    steps: Sequence[StepRecord],
    anim: meshcat.animation.Animation,
    t0: float,
    fps: float,
) -> None:
    """Add the bars, plates and ground markers of ``track`` for ``steps`` under ``world`` (whose MeshCat path
    is ``root``), and to ``anim`` (frames at ``fps`` from time ``t0``) the keyframes that raise each bar out
    of the ground at its step's impact (below the ground before: hidden by it)."""
    w = track.width
    node = world["speed"]
    for k, m in enumerate(track.marks(steps)):
        colour = mg.MeshLambertMaterial(color=m["colour"])
        bar = node[f"bar{k:04d}"]
        height = max(m["height"], 1e-3)
        bar.set_object(mg.Box([w, w, height]), colour)
        shown = _placed(m["x"], track.offset, height / 2)
        hidden = _placed(m["x"], track.offset, -height / 2 - BELOW)
        bar.set_transform(hidden)
        plate = node[f"plate{k:04d}"]
        plate.set_object(mg.Box([3 * w, 3 * w, 0.006]), mg.MeshLambertMaterial(color=0x555555))
        plate.set_transform(_placed(m["x"], track.offset, m["level"]))
        foot = node[f"foot{k:04d}"]
        foot.set_object(mg.Box([0.06, 0.12, 0.004]), colour)
        foot.set_transform(_placed(m["x"], 0.0, 0.002))
        frame = max(0.0, (m["t"] - t0) * fps)
        path = f"{root}/speed/bar{k:04d}"
        for key, T in ((0.0, hidden), (max(0.0, frame - 1.0), hidden), (frame, shown)):
            with anim.at_frame(vis, key) as f:
                f[path].set_transform(T)


def legend(track: SpeedTrack) -> str:
    """One line for the replay's caption: what the bars mean."""
    lo, hi = min(track.commanded), max(track.commanded)
    colours = f"yellow {lo:g} m/s to dark green {hi:g} m/s" if hi > lo else f"{lo:g} m/s"
    return (
        f"bars behind the walker: each step's measured speed ({track.scale:g} m per m/s), "
        f"rising at its impact; grey plates: the commanded speed; colour by command ({colours})"
    )
