"""Other walkers than the packaged one: other parameters (e.g. a controller's model with a wrong torso mass),
and the walker on a ground slope."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

from lcw.errors import ModelError
from lcw.model.parameters import WalkerParameters
from lcw.model.urdf import walker_urdf
from lcw.model.walker import Walker, load_walker


def walker_with(params: WalkerParameters, directory: str | Path, slope: float = 0.0) -> Walker:
    """A walker with other parameters, through its URDF (:func:`lcw.model.urdf.walker_urdf`) written in
    ``directory``, on a ground ``slope`` (rad, + downhill; :func:`sloped_walker`)."""
    path = (
        Path(directory)
        / f"walker_m{params.m:g}_MH{params.MH:g}_MT{params.MT:g}_r{params.r:g}_l{params.l:g}.urdf"
    )
    path.write_text(walker_urdf(params))
    return load_walker(path, g=params.g, slope=slope)


_SCRATCH: list[tempfile.TemporaryDirectory] = []


def plant_walker(params: WalkerParameters, slope: float = 0.0) -> Walker:
    """:func:`walker_with` in a temporary directory that lasts as long as the process (the replay reads the
    walker's URDF again), removed at exit."""
    if not _SCRATCH:
        _SCRATCH.append(tempfile.TemporaryDirectory(prefix="lcw_walkers_"))
    return walker_with(params, _SCRATCH[0].name, slope)


def sloped_walker(slope: float, urdf_path: str | Path | None = None, g: float = 9.81) -> Walker:
    """The walker on a ground inclined by ``slope`` rad (+ downhill), simulated in the slope's frame
    (:attr:`lcw.model.Walker.slope`: the ground is flat there and gravity is ``(g sin slope, -g cos slope)``).
    For a controller built on the level-ground walker the slope is an unknown tilt of gravity."""
    if not (math.isfinite(slope) and abs(slope) < math.pi / 4):
        raise ModelError(f"slope must be in (-pi/4, pi/4) rad, got {slope} rad")
    return load_walker(urdf_path, g=g, slope=slope)
