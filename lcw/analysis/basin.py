"""Basins of attraction: walk a grid of torso perturbations (angle, rate) of a post-impact state and record
which runs converge back to it, in how many steps, and at what peak torque.

One run (:func:`run_cell`) starts at ``z* + (0, offset, 0, 0, rate)`` on the post-impact section
(:mod:`lcw.analysis.section`), walks up to ``steps`` steps under a fresh controller with all of the
simulator's physical checks, and measures the error of each post-impact state against z* with ``error``
(:func:`lcw.analysis.section.section_error`, all five coordinates, or
:func:`lcw.analysis.section.torso_section_error`, the torso's two). It has converged when every step walked
is physical and the error stays <= ``tol`` from some step to the end. :func:`basin_scan` runs the whole grid
.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from lcw.analysis.poincare import ControllerFactory, run_from_section
from lcw.analysis.section import post_impact, section_error
from lcw.errors import StepMapError
from lcw.model.parameters import within_torque_limit
from lcw.model.walker import Walker
from lcw.sim import SimulationOptions, StepRecord

ErrorMeasure = Callable[[np.ndarray, np.ndarray], float]
"""error(z, z*) of a post-impact section state against the centre of the grid."""


@dataclass(frozen=True)
class BasinCell:
    """One run of the grid.

    Attributes:
        offset, rate: the torso perturbation (rad, rad/s).
        status: the simulator's status ("walking" if every step taken was physical).
        errors: the error after each step taken (rad, rad/s), the start's first.
        steps_to_converge: the number of steps after which the error stays <= tol (0: the start already is),
            -1 if the run did not converge.
        peak_torque: largest |u| of the run (N m).
        decisions, failed_decisions: the controller's decisions and those that kept an older plan (0 for a
            controller without decisions).
        wall_time: s.
    """

    offset: float
    rate: float
    status: str
    errors: tuple[float, ...]
    steps_to_converge: int
    peak_torque: float
    decisions: int = 0
    failed_decisions: int = 0
    wall_time: float = 0.0

    @property
    def converged(self) -> bool:
        """Walked physically and converged (see the module doc)."""
        return self.steps_to_converge >= 0

    @property
    def converged_at(self) -> int | None:
        """The first step index from whose impact on the error stays <= tol (None if never)."""
        return max(self.steps_to_converge - 1, 0) if self.converged else None

    @property
    def final_error(self) -> float:
        """The error after the last step taken."""
        return self.errors[-1]

    @property
    def steps(self) -> int:
        """Steps taken."""
        return len(self.errors) - 1

    def as_dict(self) -> dict:
        """JSON-ready."""
        return {
            "offset_rad": self.offset,
            "rate_rad_per_s": self.rate,
            "status": self.status,
            "converged": self.converged,
            "converged_at": self.converged_at,
            "steps_to_converge": self.steps_to_converge,
            "final_error": self.final_error,
            "errors": list(self.errors),
            "peak_torque_Nm": self.peak_torque,
            "decisions": self.decisions,
            "failed_decisions": self.failed_decisions,
            "steps": self.steps,
        }


def run_cell(
    walker: Walker,
    factory: ControllerFactory,
    z_star: ArrayLike,
    offset: float,
    rate: float,
    *,
    steps: int,
    tol: float,
    error: ErrorMeasure = section_error,
    settled_tol: float | None = None,
    options: SimulationOptions | None = None,
) -> BasinCell:
    """One run from ``z* + (0, offset, 0, 0, rate)`` (module doc). With ``settled_tol`` the run stops early
    once the error is <= settled_tol (on the orbit to integration accuracy: it stays there if z* is
    stable)."""
    z_star = np.asarray(z_star, dtype=float)
    z0 = z_star + np.array([0.0, offset, 0.0, 0.0, rate])
    errors = [error(z0, z_star)]
    peaks: list[float] = []

    def on_step(rec: StepRecord) -> bool:
        errors.append(error(post_impact(rec), z_star))
        peaks.append(float(np.max(rec.max_abs_torque)))
        return settled_tol is not None and errors[-1] <= settled_tol

    controller = factory()
    t0 = time.perf_counter()
    try:
        res = run_from_section(walker, lambda: controller, z0, steps, options, on_step)
        status = res.status
        if not res.ok and res.trajectory.u.size:
            peaks.append(float(np.abs(res.trajectory.u).max()))
    except StepMapError as exc:  # a controller may raise it; a failed run
        status = f"error: {exc}"
    k = len(errors)
    while k > 0 and errors[k - 1] <= tol:
        k -= 1
    converged = status == "walking" and errors[-1] <= tol
    decisions = getattr(controller, "decisions", [])
    return BasinCell(
        offset=float(offset),
        rate=float(rate),
        status=status,
        errors=tuple(errors),
        steps_to_converge=k if converged else -1,
        peak_torque=max(peaks) if peaks else math.nan,
        decisions=len(decisions),
        failed_decisions=sum(1 for d in decisions if d.failed),
        wall_time=time.perf_counter() - t0,
    )


@dataclass
class BasinResult:
    """A grid of runs, indexed [i_offset, j_rate] (see :class:`BasinCell`).

    Attributes:
        offsets, rates: the grid (rad, rad/s); cells: the runs; steps: steps per run; tol: the convergence
        tolerance; torque_limit: the torque bound (N m) of the "within the torque limit" counts, or None.
    """

    offsets: np.ndarray
    rates: np.ndarray
    cells: list[list[BasinCell]]
    steps: int
    tol: float
    torque_limit: float | None = None
    extra: dict = field(default_factory=dict)

    def _grid(self, get: Callable[[BasinCell], object], dtype: type) -> np.ndarray:
        return np.array([[get(c) for c in row] for row in self.cells], dtype=dtype)

    @property
    def converged(self) -> np.ndarray:
        """(n_offsets, n_rates) converged runs."""
        return self._grid(lambda c: c.converged, bool)

    @property
    def settle_step(self) -> np.ndarray:
        """Steps until the error stays <= tol (-1: not converged)."""
        return self._grid(lambda c: c.steps_to_converge, int)

    @property
    def peak_torque(self) -> np.ndarray:
        """Peak |u| of each run (N m)."""
        return self._grid(lambda c: c.peak_torque, float)

    @property
    def final_error(self) -> np.ndarray:
        """The error after each run's last step."""
        return self._grid(lambda c: c.final_error, float)

    @property
    def status(self) -> np.ndarray:
        """The simulator's status of each run."""
        return self._grid(lambda c: c.status, object)

    def converged_within(self, torque_limit: float | None) -> np.ndarray:
        """Converged and, if a limit is given, peak torque <= torque_limit (N m)."""
        if torque_limit is None:
            return self.converged
        return self.converged & within_torque_limit(self.peak_torque, torque_limit)

    def largest_box(self, torque_limit: float | None = None) -> tuple[float, float]:
        """Half-widths (rad, rad/s) of the largest centred grid box whose every point converged."""
        ok = self.converged_within(torque_limit)
        i0 = int(np.argmin(np.abs(self.offsets)))
        j0 = int(np.argmin(np.abs(self.rates)))
        best, best_key = (0.0, 0.0), (-1, -1.0)
        if not ok[i0, j0]:
            return best
        # grow symmetric index boxes; keep the all-converged one with the most grid points
        for a in range(0, min(i0, len(self.offsets) - 1 - i0) + 1):
            for b in range(0, min(j0, len(self.rates) - 1 - j0) + 1):
                if ok[i0 - a : i0 + a + 1, j0 - b : j0 + b + 1].all():
                    cand = (
                        float(min(abs(self.offsets[i0 - a]), abs(self.offsets[i0 + a]))),
                        float(min(abs(self.rates[j0 - b]), abs(self.rates[j0 + b]))),
                    )
                    key = ((2 * a + 1) * (2 * b + 1), cand[0] + cand[1])
                    if key > best_key:
                        best, best_key = cand, key
        return best

    def as_dict(self) -> dict:
        """JSON-ready summary."""
        box = self.largest_box()
        d = {
            "offsets_rad": self.offsets.tolist(),
            "rates_rad_per_s": self.rates.tolist(),
            "converged": self.converged.tolist(),
            "settle_step": self.settle_step.tolist(),
            "peak_torque_Nm": self.peak_torque.tolist(),
            "final_error": self.final_error.tolist(),
            "status": self.status.tolist(),
            "steps": self.steps,
            "tol": self.tol,
            "converged_fraction": float(self.converged.mean()),
            "largest_converged_box": {"offset_rad": box[0], "rate_rad_per_s": box[1]},
        }
        if self.torque_limit is not None:
            box_u = self.largest_box(self.torque_limit)
            d["torque_limit_Nm"] = self.torque_limit
            d["converged_within_torque_limit_fraction"] = float(
                self.converged_within(self.torque_limit).mean()
            )
            d["largest_converged_box_within_torque_limit"] = {
                "offset_rad": box_u[0],
                "rate_rad_per_s": box_u[1],
            }
        d.update(self.extra)
        return d


def basin_scan(
    walker: Walker,
    factory: ControllerFactory,
    z_star: ArrayLike,
    offsets: ArrayLike,
    rates: ArrayLike,
    *,
    steps: int = 15,
    tol: float = 1e-3,
    error: ErrorMeasure = section_error,
    settled_tol: float | None = 1e-7,
    options: SimulationOptions | None = None,
    torque_limit: float | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BasinResult:
    """:func:`run_cell` for every grid point (module doc); ``progress(done, total)`` after each run."""
    offsets = np.asarray(offsets, dtype=float)
    rates = np.asarray(rates, dtype=float)
    points = [(o, r) for o in offsets for r in rates]
    cells = []
    for done, (offset, rate) in enumerate(points, start=1):
        cells.append(
            run_cell(
                walker,
                factory,
                z_star,
                offset,
                rate,
                steps=steps,
                tol=tol,
                error=error,
                settled_tol=settled_tol,
                options=options,
            )
        )
        if progress is not None:
            progress(done, len(points))
    grid = [cells[i * rates.size : (i + 1) * rates.size] for i in range(offsets.size)]
    return BasinResult(offsets, rates, grid, steps, tol, torque_limit)
