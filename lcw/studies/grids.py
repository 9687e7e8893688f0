"""The basin sweep: a grid of torso perturbations (angle, rate) of a post-impact state, one case per grid
point, run on :mod:`lcw.sweeps.campaign` (``scripts/basin.py`` and ``scripts/analyze.py``'s heat map).

A :class:`BasinCase` is :func:`lcw.analysis.basin.run_cell` of a controller named by
:class:`lcw.controllers.ControllerRef`, from ``centre + (0, offset, 0, 0, rate)``; its row holds the
cell's numbers (status, steps, errors after each step, peak torque, decisions). :func:`basin_result` puts the
rows of a grid back together as a :class:`lcw.analysis.basin.BasinResult` (for the tables, the JSON and the
heat map).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, ClassVar, TypedDict

import numpy as np

from lcw.analysis.basin import BasinCell, BasinResult, run_cell
from lcw.analysis.section import section_error, torso_section_error
from lcw.controllers import ControllerRef, shared_walker
from lcw.errors import SweepError
from lcw.sweeps import CaseFields, Sweep

if TYPE_CHECKING:
    from typing_extensions import Unpack

ERRORS = {"section": section_error, "torso": torso_section_error}
"""The error measures of a basin case by name: all five section coordinates, or the torso's two."""


@dataclass(frozen=True)
class BasinCase(CaseFields):
    """One grid point of a basin (module doc).

    Attributes:
        controller: the controller, by name.
        centre: the post-impact section state z* the grid is centred on (rad, rad/s; 5 numbers).
        offset, rate: the torso perturbation (rad, rad/s).
        steps: steps walked, >= 1; tol: the convergence tolerance (rad, rad/s), > 0.
        error: "section" or "torso" (:data:`ERRORS`).
        settled_tol: stop early once the error is <= this (rad, rad/s), or None: walk every step.
    """

    kind: ClassVar[str] = "basin"
    controller: ControllerRef
    centre: tuple[float, ...]
    offset: float
    rate: float
    steps: int
    tol: float = 1e-3
    error: str = "torso"
    settled_tol: float | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "centre", tuple(float(v) for v in self.centre))
        for name in ("offset", "rate", "tol"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if len(self.centre) != 5 or not all(math.isfinite(v) for v in self.centre):
            raise SweepError(f"basin centre must be 5 finite numbers (rad, rad/s), got {self.centre}")
        if self.error not in ERRORS:
            raise SweepError(f"basin error must be one of {', '.join(ERRORS)}, got {self.error!r}")
        if not (isinstance(self.steps, int) and self.steps >= 1):
            raise SweepError(f"basin steps must be an integer >= 1, got {self.steps!r}")
        if not self.tol > 0:
            raise SweepError(f"basin tol must be > 0 (rad, rad/s), got {self.tol}")

    def prepare(self) -> None:
        self.controller.warm()

    def run(self) -> dict:
        walker, spec = shared_walker(), self.controller.spec()
        cell = run_cell(
            walker,
            spec.factory(walker),
            self.centre,
            self.offset,
            self.rate,
            steps=self.steps,
            tol=self.tol,
            error=ERRORS[self.error],
            settled_tol=self.settled_tol,
        )
        d = cell.as_dict()
        return {
            "status": cell.status,
            "steps_taken": cell.steps,
            "converged": cell.converged,
            "steps_to_converge": cell.steps_to_converge,
            "converged_at": cell.converged_at,
            "final_error": cell.final_error,
            "errors": d["errors"],
            "peak_torque_Nm": cell.peak_torque,
            "decisions_taken": cell.decisions,
            "failed_decisions": cell.failed_decisions,
        }


def basin_cases(
    controller: ControllerRef,
    centre: Sequence[float] | np.ndarray,
    offsets: Sequence[float] | np.ndarray,
    rates: Sequence[float] | np.ndarray,
    steps: int,
    tol: float = 1e-3,
    error: str = "torso",
    settled_tol: float | None = None,
) -> list[BasinCase]:
    """The cases of a grid, offsets outer, rates inner."""
    return [
        BasinCase(controller, tuple(centre), float(o), float(r), steps, tol, error, settled_tol)
        for o in offsets
        for r in rates
    ]


def cell_of(row: dict) -> BasinCell:
    """The :class:`lcw.analysis.basin.BasinCell` of a basin row (a fault row: its status, no steps)."""
    errors = row.get("errors")
    return BasinCell(
        offset=row["offset"],
        rate=row["rate"],
        status=row["status"],
        errors=tuple(math.nan if e is None else e for e in errors) if errors else (math.nan,),
        steps_to_converge=-1 if row.get("steps_to_converge") is None else row["steps_to_converge"],
        peak_torque=math.nan if row.get("peak_torque_Nm") is None else row["peak_torque_Nm"],
        decisions=row.get("decisions_taken") or 0,
        failed_decisions=row.get("failed_decisions") or 0,
        wall_time=row["wall_time_s"],
    )


def basin_result(
    offsets: Sequence[float] | np.ndarray,
    rates: Sequence[float] | np.ndarray,
    rows: Sequence[dict],
    steps: int,
    tol: float,
    torque_limit: float | None,
) -> BasinResult:
    """The grid of :func:`basin_cases`' rows (offsets outer, rates inner) as a BasinResult."""
    offsets, rates = np.asarray(offsets, dtype=float), np.asarray(rates, dtype=float)
    cells = [cell_of(r) for r in rows]
    grid = [cells[i * rates.size : (i + 1) * rates.size] for i in range(offsets.size)]
    return BasinResult(offsets, rates, grid, steps, tol, torque_limit)


class CellOptions(TypedDict, total=False):
    """The keyword options of :func:`basin_cases` that :func:`torso_basin` passes on."""

    tol: float
    error: str
    settled_tol: float | None


def torso_basin(
    sweep: Sweep,
    controller: ControllerRef,
    centre: Sequence[float] | np.ndarray,
    offsets: Sequence[float] | np.ndarray,
    rates: Sequence[float] | np.ndarray,
    steps: int,
    torque_limit: float | None = None,
    **cell: Unpack[CellOptions],
) -> tuple[BasinResult, list[dict]]:
    """The basin of ``controller`` around ``centre`` on ``sweep`` (``cell``: ``tol``, ``error``,
    ``settled_tol`` of :func:`basin_cases`): the result (its counts within ``torque_limit`` N m, default the
    controller's u_max) and the rows."""
    cases = basin_cases(controller, centre, offsets, rates, steps, **cell)
    if not cases:
        raise SweepError("a basin needs at least one torso offset and one rate")
    rows = sweep.run(cases, unit="run")
    limit = controller.spec().limits.u_max if torque_limit is None else torque_limit
    return basin_result(offsets, rates, rows, steps, cases[0].tol, limit), rows
