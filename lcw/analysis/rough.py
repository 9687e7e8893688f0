"""Randomly rough ground drawn from the run's seed (Byl & Tedrake, *Metastable walking machines*, 2009): a
stochastic disturbance like the sensor noise and the random pushes, each run walking on its own rough ground.
:class:`RoughGround` says how rough; :meth:`RoughGround.draw` is the ground of one run.

The ground is :func:`lcw.model.ground.rough_ground` (flat up to :data:`lcw.model.ground.ROUGH_START` plus a
random fraction of a block, :meth:`RoughGround.start`, then blocks whose height changes by N(0, sigma^2) m at
every edge) with the ground seed
:func:`ground_seed` derives from the run's seed on a stream of its own (:data:`ROUGH_GROUND_STREAM`), so that
adding rough ground to a run leaves its noise and its random pushes as they were, and the heights are not
the noise's draws.

The step-to-step state on rough ground (the chain of :mod:`lcw.studies.mfpt`) is the post-impact section
state z (:mod:`lcw.analysis.section`) and the last step's height change h (m, + up: the stance foot's block
less the trailing foot's), :data:`ROUGH_SECTION_NAMES`: after a step up or down the legs no longer satisfy
q1 + q2 = 0, and h gives q2 back (:func:`from_rough_section`). One step of the chain from x = (z, h) walks
:meth:`RoughGround.step_ground`: the trailing foot's block h below the stance foot's, the stance foot at a
uniformly random place on its block, and blocks ahead whose height changes by N(0, sigma^2) at every edge,
as on the walks' rough ground.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from lcw.analysis.section import from_section
from lcw.errors import DisturbanceError
from lcw.model.ground import (
    BLOCK_WIDTH,
    BLOCK_WIDTH_RANGE,
    MAX_ROUGHNESS,
    MAX_STEP,
    ROUGH_PER_STEP,
    ROUGH_START,
    Ground,
    rough_ground,
)

ROUGH_SECTION_NAMES = ("q1", "q3", "dq1", "dq2", "dq3", "h")
"""The step-to-step state on rough ground: the post-impact section's coordinates and the last step's height
change h (m)."""

ROUGH_GROUND_STREAM = 2
"""The rough ground's seed is ``ground_seed(seed)``, from ``numpy.random.SeedSequence([seed,
ROUGH_GROUND_STREAM])``: a stream apart from the noise's ``default_rng(seed)`` and the random pushes'
stream 1 (:data:`lcw.analysis.disturbances.RANDOM_PUSH_STREAM`)."""


def ground_seed(seed: int) -> int:
    """The seed of :func:`lcw.model.ground.rough_ground` for the run with ``seed`` (an integer >= 0), an
    integer in [0, 2^32)."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DisturbanceError(f"the run's seed must be an integer >= 0, got {seed!r}", "seed")
    return int(np.random.SeedSequence([int(seed), ROUGH_GROUND_STREAM]).generate_state(1)[0])


@dataclass(frozen=True)
class RoughGround:
    """Rough ground drawn from the run's seed (module doc).

    Attributes:
        sigma: standard deviation of the height change at every edge (m), in (0, :data:`MAX_ROUGHNESS`].
        width: the blocks' width (m), in :data:`lcw.model.ground.BLOCK_WIDTH_RANGE`.

    Raises :class:`lcw.errors.DisturbanceError` (field "rough") for a sigma or a width out of range.
    """

    sigma: float
    width: float = BLOCK_WIDTH

    def __post_init__(self) -> None:
        if not (_real(self.sigma) and 0.0 < self.sigma <= MAX_ROUGHNESS):
            raise DisturbanceError(
                f"rough ground sigma must be in (0, {MAX_ROUGHNESS:g}] m, got {self.sigma!r} m", "rough"
            )
        lo, hi = BLOCK_WIDTH_RANGE
        if not (_real(self.width) and lo <= self.width <= hi):
            raise DisturbanceError(
                f"rough ground block width must be in [{lo:g}, {hi:g}] m, got {self.width!r} m", "rough"
            )

    def length(self, steps: int) -> float:
        """How far past its start (:meth:`start`) the ground of a run of ``steps`` steps is rough
        (m): :data:`lcw.model.ground.ROUGH_PER_STEP` per step, farther than the walker can go."""
        if not (isinstance(steps, (int, np.integer)) and steps >= 1):
            raise DisturbanceError(f"rough ground needs the run's steps, >= 1, got {steps!r}", "rough")
        return ROUGH_PER_STEP * int(steps)

    def start(self, seed: int) -> float:
        """Where the run with ``seed`` finds its first edge (m): :data:`lcw.model.ground.ROUGH_START` plus
        u, drawn uniformly in [0, width) (``default_rng(ground_seed(seed) + [1])``), so that the walks'
        footfalls meet the blocks at every phase (a walk near its orbit steps the same length every step,
        and from one start it would put its feet at the same places on the blocks in every run)."""
        u = np.random.default_rng([ground_seed(seed), 1]).uniform(0.0, self.width)
        return ROUGH_START + float(u)

    def draw(self, seed: int, steps: int) -> Ground:
        """The ground of a run of ``steps`` steps with ``seed``: ``rough_ground(sigma, width,
        ground_seed(seed), length(steps), start(seed))``. The heights go edge by edge, so a shorter run's
        ground is the start of a longer one's."""
        return rough_ground(self.sigma, self.width, ground_seed(seed), self.length(steps), self.start(seed))

    def step_ground(self, seed: int, height: float) -> Ground:
        """The ground of one step from a stance foot at x = 0 (module doc): an edge at -u behind it (u drawn
        uniformly in [0, width)) with the trailing foot's block ``height`` m below (m, + up: the last step's
        height change), then edges every ``width`` m from ``width - u`` on, over
        :data:`lcw.model.ground.ROUGH_PER_STEP`, the height changing by N(0, sigma^2) at each (all drawn
        from ``default_rng(ground_seed(seed))``)."""
        if not (_real(height) and abs(height) <= MAX_STEP):
            raise DisturbanceError(f"the last step's height change must be within +-{MAX_STEP:g} m", "rough")
        rng = np.random.default_rng(ground_seed(seed))
        u = float(rng.uniform(0.0, self.width))
        n = int(math.ceil(ROUGH_PER_STEP / self.width))
        edges = [-u, *(self.width * (k + 1) - u for k in range(n))]
        heights = [-float(height), 0.0, *np.cumsum(rng.normal(0.0, self.sigma, n)).tolist()]
        return Ground(tuple(edges), tuple(heights))

    def as_dict(self) -> dict:
        """JSON-ready: ``{"sigma_m", "block_width_m", "start_m", "per_step_m"}`` (``start_m``: the earliest
        start, :data:`lcw.model.ground.ROUGH_START`; a run's own is within a block width past it)."""
        return {
            "sigma_m": self.sigma,
            "block_width_m": self.width,
            "start_m": ROUGH_START,
            "per_step_m": ROUGH_PER_STEP,
        }

    def describe(self) -> str:
        """E.g. "rough ground N(0, (0.005 m)^2) per 0.25 m block from 1-1.25 m"."""
        start = f"{ROUGH_START:g}-{ROUGH_START + self.width:g} m"
        return f"rough ground N(0, ({self.sigma:g} m)^2) per {self.width:g} m block from {start}"


def from_rough_section(x: Sequence[float], r: float) -> tuple[np.ndarray, np.ndarray]:
    """(q, dq) of the post-impact state x = (z, h) (:data:`ROUGH_SECTION_NAMES`) of a walker of leg length
    ``r`` (m): z's q1, q3 and rates, and the trailing leg's q2 that puts its foot h below the stance foot,
    ``r (cos q1 - cos q2) = -h``, on the side of -q1 (q2 = -q1 for h = 0)."""
    v = np.asarray(x, dtype=float)
    if v.shape != (len(ROUGH_SECTION_NAMES),) or not np.all(np.isfinite(v)):
        raise DisturbanceError(
            f"a state on rough ground is {len(ROUGH_SECTION_NAMES)} finite numbers", "rough"
        )
    q, dq = from_section(v[:5])
    c = math.cos(q[0]) + v[5] / r
    if abs(c) > 1.0:
        raise DisturbanceError(
            f"no leg angle puts the trailing foot {v[5]:g} m below the stance foot", "rough"
        )
    if v[5] != 0.0:
        q[1] = math.copysign(math.acos(c), -q[0])
    return q, dq


def _real(value: object) -> bool:
    return (
        not isinstance(value, bool)
        and isinstance(value, (int, float, np.integer, np.floating))
        and math.isfinite(float(value))
    )


__all__ = ["ROUGH_GROUND_STREAM", "ROUGH_SECTION_NAMES", "RoughGround", "from_rough_section", "ground_seed"]
