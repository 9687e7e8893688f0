"""The guard on a ground of blocks (:class:`lcw.model.ground.Ground`), and what a touchdown there is.

On lcw's level ground the swing foot meets the ground at the stance foot's level, which the guards of
:mod:`lcw.sim.hybrid` express in the angles alone. On a ground of blocks the swing foot meets the ground
**under it**: the block at the swing foot's x, at that block's height relative to the stance foot. The
swing foot is the full-length swing leg's end, ``p = r (sin q1 - sin q2, cos q1 - cos q2)``, as on level
ground, and the telescope covers it where it covers it there: behind the stance foot, and just ahead of it
where the full-length end passes a fraction of a millimetre under the stance foot's level until q1 + q2
turns negative (the paper's telescopic-leg assumption). With c(p) the foot's clearance over blocks
(:meth:`lcw.model.ground.LocalGround.clearance`: continuous, zero exactly on the tops and on the vertical
faces, positive above the ground), the guards become:

- :class:`lcw.sim.FootContact`: two guard functions, either ending the step. The first is the level ground's
  own over the stance foot's block, ``sin((q1 + q2) / 2)`` (zero exactly where q1 + q2 is) limited by the
  swing foot's distances from that block's faces (over r): the swing foot reaching the stance foot's level
  there. The second, ``-c(p) / r`` over the other blocks: the swing foot reaching another block's top or
  striking its face. Apart, the telescope's cover over the stance foot's block does not hide a block's face
  just ahead of the stance foot;
- :class:`lcw.sim.StanceAngle`: the level ground's ``max(min(q1 - angle, (tol - h) / r), (-tol - h) / r)``
  with the heights ``h - tol`` and ``h + tol`` over the ground replaced by the clearances of the points
  ``tol`` below and above the foot over all blocks, ``max(min(q1 - angle, -c(p - tol e_y) / r),
  -c(p + tol e_y) / r)``.

The step ends at a guard function's upward zero crossing with q1 > q2, as on level ground, on both
integrators (the compiled one packs the blocks into the guard's kernel arguments, kinds 2 and 3). Where the
swing foot then is says what happened (:meth:`lcw.model.ground.LocalGround.contact`): on a block's top it is
a touchdown like any other (the impact of eq. 7 depends on q and dq only), on a block's vertical face a
trip, which ends the walk (:func:`lcw.sim.simulate`, status "tripped").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.errors import ControllerError
from lcw.model.ground import LocalGround
from lcw.sim.hybrid import FootContact, Guard, StanceAngle


def sensed_step_height(q_post: np.ndarray, r: float) -> float:
    """The height of the new stance foot over the old one (m, + up) from the legs' angles just after an
    impact (relabeled, eq. 8): ``r (cos q2 - cos q1)``, the pre-impact ``r (cos q1 - cos q2)`` (the impact
    leaves q as it is). What a controller can tell of the ground at touchdown from its own joint measurement,
    on a walker of leg length ``r`` (m)."""
    return r * (math.cos(q_post[1]) - math.cos(q_post[0]))


def swing_foot(q: np.ndarray, r: float) -> tuple[float, float]:
    """(x, y) of the full-length swing leg's end relative to the stance foot (m)."""
    return r * (math.sin(q[0]) - math.sin(q[1])), r * (math.cos(q[0]) - math.cos(q[1]))


@dataclass(frozen=True)
class BlockGuard:
    """A guard of :mod:`lcw.sim.hybrid` (``base``: :class:`lcw.sim.FootContact` or
    :class:`lcw.sim.StanceAngle`) on the blocks within reach of the stance foot (``ground``), module doc."""

    base: FootContact | StanceAngle
    ground: LocalGround

    @property
    def tolerance(self) -> float:
        """The base guard's tolerance (m)."""
        return self.base.tolerance

    def value(self, q: np.ndarray, r: float) -> float:
        x, y = swing_foot(q, r)
        g = self.ground
        if isinstance(self.base, FootContact):
            return g.within_stance_block(x, r * math.sin(0.5 * (q[0] + q[1]))) / r
        tol = self.base.tolerance
        return max(min(q[0] - self.base.angle, -g.clearance(x, y - tol) / r), -g.clearance(x, y + tol) / r)

    def second_value(self, q: np.ndarray, r: float) -> float | None:
        """The second guard function of a :class:`lcw.sim.FootContact` on blocks, ``-c(p) / r`` over the
        blocks other than the stance foot's (module doc); None for a :class:`lcw.sim.StanceAngle`."""
        if not isinstance(self.base, FootContact):
            return None
        x, y = swing_foot(q, r)
        return -self.ground.clearance(x, y, self.ground.stance) / r

    def kernel_args(self) -> np.ndarray:
        base = self.base.kernel_args()
        return np.concatenate([[base[0] + 2.0], base[1:], self.ground.kernel_args()])


def on_ground(guard: Guard, ground: LocalGround) -> Guard:
    """``guard`` on the blocks ``ground``: the guard itself on a level stretch (:attr:`LocalGround.level`),
    else its :class:`BlockGuard`; a guard of another kind has no form on blocks
    (:class:`lcw.errors.ControllerError`)."""
    if ground.level:
        return guard
    if isinstance(guard, (FootContact, StanceAngle)):
        return BlockGuard(guard, ground)
    raise ControllerError(
        f"a ground with steps needs a guard lcw can put on blocks (FootContact or StanceAngle); the "
        f"controller's guard is a {type(guard).__name__}"
    )


__all__ = ["BlockGuard", "on_ground", "sensed_step_height", "swing_foot"]
