"""Randomly rough ground drawn from the run's seed (Byl & Tedrake, *Metastable walking machines*, 2009): a
stochastic disturbance like the sensor noise and the random pushes, each run walking on its own rough ground.
:class:`RoughGround` says how rough; :meth:`RoughGround.draw` is the ground of one run.

The ground is :func:`lcw.model.ground.rough_ground` (flat up to :data:`lcw.model.ground.ROUGH_START`, then
blocks whose height changes by N(0, sigma^2) m at every edge) with the ground seed
:func:`ground_seed` derives from the run's seed on a stream of its own (:data:`ROUGH_GROUND_STREAM`), so that
adding rough ground to a run leaves its noise and its random pushes as they were, and the heights are not
the noise's draws.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import DisturbanceError
from lcw.model.ground import (
    BLOCK_WIDTH,
    BLOCK_WIDTH_RANGE,
    MAX_ROUGHNESS,
    ROUGH_PER_STEP,
    ROUGH_START,
    Ground,
    rough_ground,
)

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
        """How far past :data:`lcw.model.ground.ROUGH_START` the ground of a run of ``steps`` steps is rough
        (m): :data:`lcw.model.ground.ROUGH_PER_STEP` per step, farther than the walker can go."""
        if not (isinstance(steps, (int, np.integer)) and steps >= 1):
            raise DisturbanceError(f"rough ground needs the run's steps, >= 1, got {steps!r}", "rough")
        return ROUGH_PER_STEP * int(steps)

    def draw(self, seed: int, steps: int) -> Ground:
        """The ground of a run of ``steps`` steps with ``seed``: ``rough_ground(sigma, width,
        ground_seed(seed), length(steps))``. The heights go edge by edge, so a shorter run's ground is the
        start of a longer one's."""
        return rough_ground(self.sigma, self.width, ground_seed(seed), self.length(steps))

    def as_dict(self) -> dict:
        """JSON-ready: ``{"sigma_m", "block_width_m", "start_m", "per_step_m"}``."""
        return {
            "sigma_m": self.sigma,
            "block_width_m": self.width,
            "start_m": ROUGH_START,
            "per_step_m": ROUGH_PER_STEP,
        }

    def describe(self) -> str:
        """E.g. "rough ground N(0, (0.005 m)^2) per 0.25 m block from 1 m"."""
        return f"rough ground N(0, ({self.sigma:g} m)^2) per {self.width:g} m block from {ROUGH_START:g} m"


def _real(value: object) -> bool:
    return (
        not isinstance(value, bool)
        and isinstance(value, (int, float, np.integer, np.floating))
        and math.isfinite(float(value))
    )


__all__ = ["ROUGH_GROUND_STREAM", "RoughGround", "ground_seed"]
