"""Grids of runs of a controller given by name: each run is a function of plain parameters, so that the grid
can run in worker processes (each builds the walker and the controller's gait once)."""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from lcw.analysis.basin import BasinCell, BasinResult, run_cell
from lcw.analysis.section import torso_section_error
from lcw.experiments.registry import ControllerSpec, controller
from lcw.experiments.walk import walk_orbit
from lcw.model.walker import Walker, load_walker


@functools.lru_cache(maxsize=8)
def _setup(name: str, decisions: int | None, overrides: tuple[str, ...]) -> tuple[Walker, ControllerSpec, np.ndarray]:
    """The walker, the controller and the post-impact state of the orbit it walks (once per process)."""
    walker = load_walker()
    spec = controller(name, walker, decisions=decisions, overrides=overrides)
    return walker, spec, walk_orbit(spec, walker).z


def torso_basin_cell(
    name: str, decisions: int | None, overrides: tuple[str, ...], offset: float, rate: float, steps: int, tol: float
) -> BasinCell:
    """One run of :func:`torso_basin` (plain arguments: it can run in another process)."""
    walker, spec, z = _setup(name, decisions, tuple(overrides))
    return run_cell(
        walker, spec.factory(walker), z, offset, rate, steps=steps, tol=tol, error=torso_section_error,
        settled_tol=None,
    )  # fmt: skip


def torso_basin(
    name: str,
    offsets: Sequence[float],
    rates: Sequence[float],
    steps: int,
    tol: float = 1e-3,
    decisions: int | None = None,
    overrides: Sequence[str] = (),
    jobs: int = 1,
) -> BasinResult:
    """The controller ``name`` from its orbit's post-impact state with the torso perturbed by every (offset,
    rate) of the grid, each run ``steps`` steps, its torso error against the orbit's
    (:func:`lcw.analysis.section.torso_section_error`); ``jobs`` worker processes."""
    offsets = np.asarray(offsets, dtype=float)
    rates = np.asarray(rates, dtype=float)
    overrides = tuple(overrides)
    points = [(float(o), float(r)) for o in offsets for r in rates]
    args = [(name, decisions, overrides, o, r, steps, tol) for o, r in points]
    if jobs <= 1:
        cells = [torso_basin_cell(*a) for a in args]
    else:
        with ProcessPoolExecutor(max_workers=min(jobs, os.cpu_count() or 1)) as pool:
            cells = list(pool.map(torso_basin_cell, *zip(*args, strict=True)))
    grid = [cells[i * rates.size : (i + 1) * rates.size] for i in range(offsets.size)]
    limits = _setup(name, decisions, overrides)[1].limits
    return BasinResult(offsets, rates, grid, steps, tol, limits.u_max)
