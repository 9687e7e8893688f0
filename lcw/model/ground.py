"""The ground the walker walks on: piecewise flat in x, horizontal blocks at their own heights.

A :class:`Ground` is given by its edges x_0 < x_1 < ... < x_{n-1} (world x, m, the initial stance foot at
x = 0) and n + 1 heights (m, + up): block 0 reaches from -inf to x_0, block i from x_{i-1} to x_i, block n
from x_{n-1} to +inf; at an edge x_i the ground is block i + 1's (a point exactly on an edge stands on the
block to its right). The default, no edge and height 0, is lcw's level ground. On a slope
(:func:`lcw.model.variants.sloped_walker`) the ground lives in the slope's frame, as the walker does: x
along the slope, the heights along its normal, the blocks' faces normal to the slope.

Two builders make the grounds of the literature's uneven-ground tests: :func:`step_edges` (at X m from the
initial stance foot the ground rises or drops by DH m; Hobbelen & Wisse 2007 use such a step as the
disturbance of the gait sensitivity norm) and :func:`rough_ground` (blocks W m wide whose heights change by
N(0, sigma^2) at every edge, from a seed; Byl & Tedrake 2009 measure the mean first passage time on it);
:meth:`Ground.plus` adds two grounds (their heights add).

The geometry the simulators use (:mod:`lcw.sim`): :meth:`Ground.local` (the blocks within reach of a
stance foot, relative to it) and :class:`LocalGround` (the swing foot's clearance over those blocks, a
continuous function zero exactly on the ground's surface, and what a contact there is: a block's top or a
block's vertical face).
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from lcw.errors import DisturbanceError

MAX_HEIGHT = 10.0
"""The largest |height| of a block (m)."""
MAX_STEP = 0.25
"""The largest |DH| of one step edge (m): a quarter of the packaged walker's leg."""
MAX_ROUGHNESS = 0.1
"""The largest sigma of rough ground (m)."""
ROUGH_START = 1.0
"""Where rough ground's first edge is (m from the initial stance foot): past the first step's landing of
every orbit of the gait family (step lengths 0.64-0.83 m), so that the first step starts on flat ground."""
BLOCK_WIDTH = 0.25
"""The default width of rough ground's blocks (m): about a third of the default gait's 0.765 m step."""
BLOCK_WIDTH_RANGE = (0.01, 10.0)
"""The widths rough ground's blocks may have (m)."""
ROUGH_PER_STEP = 1.5
"""Rough ground for a run reaches this far per step past its start (m): farther than any step of the
packaged walker (at most 2 r sin(pi/4) = 1.41 m)."""


def _number(value: object) -> float | None:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        return None
    return float(value) if math.isfinite(float(value)) else None


@dataclass(frozen=True)
class Ground:
    """Horizontal blocks at their own heights (module doc).

    Attributes:
        edges: the blocks' edges x_i (world x, m), strictly increasing, finite.
        heights: the blocks' heights (m, + up), one more than the edges, each within +-:data:`MAX_HEIGHT`.

    Raises :class:`lcw.errors.DisturbanceError` (field "ground") naming what is wrong.
    """

    edges: tuple[float, ...] = ()
    heights: tuple[float, ...] = (0.0,)

    def __post_init__(self) -> None:
        try:
            edges = tuple(self.edges)
            heights = tuple(self.heights)
        except TypeError:
            raise DisturbanceError(
                f"Ground.edges and Ground.heights must be sequences of numbers (m), got {self.edges!r} and "
                f"{self.heights!r}",
                "ground",
            ) from None
        e = [_number(v) for v in edges]
        h = [_number(v) for v in heights]
        if any(v is None for v in e):
            raise DisturbanceError(f"Ground.edges must be finite numbers (m), got {edges!r}", "ground")
        if any(v is None for v in h):
            raise DisturbanceError(f"Ground.heights must be finite numbers (m), got {heights!r}", "ground")
        if len(h) != len(e) + 1:
            raise DisturbanceError(
                f"Ground needs one height more than edges: {len(e)} edges, {len(h)} heights", "ground"
            )
        for i in range(1, len(e)):
            if not e[i] > e[i - 1]:  # type: ignore[operator]  # all numbers here
                raise DisturbanceError(
                    f"Ground.edges must increase: edge {i} at {e[i]} m is not after edge {i - 1} at "
                    f"{e[i - 1]} m",
                    "ground",
                )
        worst = max(abs(v) for v in h)  # type: ignore[arg-type]  # all numbers here
        if worst > MAX_HEIGHT:
            raise DisturbanceError(
                f"Ground.heights must be within +-{MAX_HEIGHT:g} m, got a block at {worst:g} m", "ground"
            )
        object.__setattr__(self, "edges", tuple(e))
        object.__setattr__(self, "heights", tuple(h))

    @property
    def level(self) -> bool:
        """True for a ground without edges (one height everywhere)."""
        return not self.edges

    def block(self, x: float) -> int:
        """Index of the block at world x (m); a point on an edge stands on the block to its right."""
        return bisect.bisect_right(self.edges, x)

    def height_at(self, x: float) -> float:
        """The ground's height at world x (m)."""
        return self.heights[self.block(x)]

    def plus(self, other: Ground) -> Ground:
        """The ground whose height is this one's plus ``other``'s at every x (edges of both; an edge where
        the two changes cancel is dropped)."""
        xs = sorted(set(self.edges) | set(other.edges))
        heights = [self.heights[0] + other.heights[0]]
        edges: list[float] = []
        for x in xs:
            h = self.height_at(x) + other.height_at(x)
            if h != heights[-1]:
                edges.append(x)
                heights.append(h)
        return Ground(tuple(edges), tuple(heights))

    def local(self, x: float, y: float, reach: float) -> LocalGround:
        """The blocks within ``reach`` (m) of a stance foot at world (x, y), relative to it (the edges in
        (x - reach, x + reach) and the heights of the blocks between them, less y)."""
        lo = bisect.bisect_right(self.edges, x - reach)
        hi = bisect.bisect_left(self.edges, x + reach)
        return LocalGround(
            x,
            y,
            tuple(e - x for e in self.edges[lo:hi]),
            tuple(h - y for h in self.heights[lo : hi + 1]),
            tuple(self.heights[lo : hi + 1]),
        )

    def to_json(self) -> dict[str, list[float]]:
        """``{"edges_m": [...], "heights_m": [...]}``; :meth:`from_json` reads it back."""
        return {"edges_m": list(self.edges), "heights_m": list(self.heights)}

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> Ground:
        """The ground of :meth:`to_json`; a missing or bad key raises :class:`lcw.errors.DisturbanceError`
        naming it."""
        if not isinstance(data, Mapping):
            raise DisturbanceError(
                f"a ground must be a mapping with edges_m and heights_m, got {data!r}", "ground"
            )
        for key in ("edges_m", "heights_m"):
            if not isinstance(data.get(key), list):
                raise DisturbanceError(
                    f"ground: {key} must be a list of numbers (m), got {data.get(key)!r}", "ground"
                )
        unknown = sorted(set(data) - {"edges_m", "heights_m"})
        if unknown:
            raise DisturbanceError(f"ground: unknown keys {', '.join(unknown)}", "ground")
        return cls(tuple(data["edges_m"]), tuple(data["heights_m"]))

    def describe(self) -> str:
        """One line: each change (up to three edges), or the edges' range and the heights' ("level ground"
        without edges)."""
        if self.level:
            return "level ground" + (f" at {self.heights[0]:g} m" if self.heights[0] else "")
        if len(self.edges) <= 3:
            changes = ", ".join(
                f"{100 * (self.heights[i + 1] - self.heights[i]):+.3g} cm at x = {x:g} m"
                for i, x in enumerate(self.edges)
            )
            return f"ground: {changes}"
        return (
            f"ground: {len(self.edges)} edges in {self.edges[0]:g}..{self.edges[-1]:g} m, heights "
            f"{min(self.heights):.3g}..{max(self.heights):.3g} m"
        )


FLAT = Ground()
"""lcw's level ground: no edge, height 0."""


def step_edges(changes: Iterable[tuple[float, float]]) -> Ground:
    """The ground that changes by DH m (+ up) at X m from the initial stance foot, for each (X, DH) of
    ``changes``, flat at 0 before the first; two changes at the same X add, a change of 0 is no edge.

    Raises :class:`lcw.errors.DisturbanceError` (field "step_edges") for X <= 0 (the initial stance foot
    stands at height 0), a non-finite value, or |DH| > :data:`MAX_STEP`.
    """
    total: dict[float, float] = {}
    for item in changes:
        x, dh = (_number(v) for v in item)
        if x is None or dh is None:
            raise DisturbanceError(f"a step edge needs a finite X (m) and DH (m), got {item!r}", "step_edges")
        if not x > 0.0:
            raise DisturbanceError(
                f"a step edge's X must be > 0 m (ahead of the initial stance foot, which stands at height "
                "0), "
                f"got {x:g} m",
                "step_edges",
            )
        if abs(dh) > MAX_STEP:
            raise DisturbanceError(
                f"a step edge's DH must be within +-{MAX_STEP:g} m, got {dh:g} m at {x:g} m", "step_edges"
            )
        total[x] = total.get(x, 0.0) + dh
    edges: list[float] = []
    heights = [0.0]
    for x in sorted(total):
        if total[x] != 0.0:
            edges.append(x)
            heights.append(heights[-1] + total[x])
    return Ground(tuple(edges), tuple(heights))


def rough_ground(
    sigma: float, width: float = BLOCK_WIDTH, seed: int = 0, length: float = 30.0, start: float = ROUGH_START
) -> Ground:
    """Rough ground: flat at 0 up to ``start`` (m), then blocks ``width`` m wide up to ``start + length``
    whose height changes by a draw of N(0, sigma^2) (m) at every edge (``numpy.random.default_rng(seed)``,
    in the order of the edges), then flat at the last block's height.

    Raises :class:`lcw.errors.DisturbanceError` naming the field ("rough_ground" for sigma outside
    [0, :data:`MAX_ROUGHNESS`], "block_width" for a width outside :data:`BLOCK_WIDTH_RANGE`, "ground_seed" for
    a seed that is not an integer >= 0, "ground" for a start or length that is not a finite number > 0).
    """
    s, w = _number(sigma), _number(width)
    if s is None or not 0.0 <= s <= MAX_ROUGHNESS:
        raise DisturbanceError(
            f"rough ground's sigma must be in [0, {MAX_ROUGHNESS:g}] m, got {sigma!r}", "rough_ground"
        )
    lo, hi = BLOCK_WIDTH_RANGE
    if w is None or not lo <= w <= hi:
        raise DisturbanceError(f"the block width must be in [{lo:g}, {hi:g}] m, got {width!r}", "block_width")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise DisturbanceError(f"the ground's seed must be an integer >= 0, got {seed!r}", "ground_seed")
    x0, span = _number(start), _number(length)
    if x0 is None or x0 <= 0.0 or span is None or span <= 0.0:
        raise DisturbanceError(
            f"rough ground's start and length must be > 0 m, got start {start!r}, length {length!r}", "ground"
        )
    n = int(math.ceil(span / w - 1e-9))
    changes = np.random.default_rng(int(seed)).normal(0.0, s, n)
    edges = x0 + w * np.arange(n)
    heights = np.concatenate([[0.0], np.cumsum(changes)])
    return Ground(tuple(float(e) for e in edges), tuple(float(h) for h in heights))


@dataclass(frozen=True)
class LocalGround:
    """The blocks within reach of a stance foot (:meth:`Ground.local`), relative to it.

    Attributes:
        x, y: the stance foot's world position (m).
        edges: the edges relative to the stance foot (m, + ahead), increasing.
        heights: the blocks' heights relative to the stance foot (m), one more than the edges.
        world_heights: the same blocks' world heights (m).
    """

    x: float
    y: float
    edges: tuple[float, ...]
    heights: tuple[float, ...]
    world_heights: tuple[float, ...]

    @property
    def level(self) -> bool:
        """True when no edge is within reach and the stance foot's block is the only one (relative height 0):
        the swing foot meets the ground at the stance foot's level, as on lcw's level ground."""
        return not self.edges and self.heights == (0.0,)

    @property
    def stance(self) -> int:
        """Index of the stance foot's block: the one at x = 0 whose relative height is 0 (a foot on an edge
        stands on the higher block's corner, which may be the block to the edge's left)."""
        b = self.block(0.0)
        if self.heights[b] != 0.0 and b > 0 and self.edges[b - 1] == 0.0 and self.heights[b - 1] == 0.0:
            return b - 1
        return b

    def block(self, x: float) -> int:
        """Index (into :attr:`heights`) of the block at x relative to the stance foot (m)."""
        return bisect.bisect_right(self.edges, x)

    def height_at(self, x: float) -> float:
        """The ground's height at x (m, both relative to the stance foot)."""
        return self.heights[self.block(x)]

    def _depth(self, i: int, x: float, top_depth: float) -> float:
        """Block i's column depth of a point at x whose depth under the top is ``top_depth`` (m)."""
        depth = top_depth
        if i > 0:
            depth = min(depth, x - self.edges[i - 1])
        if i < len(self.edges):
            depth = min(depth, self.edges[i] - x)
        return depth

    def clearance(self, x: float, y: float, skip: int = -1) -> float:
        """The clearance of a point (x, y) (m, relative to the stance foot) over the blocks (block ``skip``
        left out; -1: none), continuous in x and y and zero exactly on the ground's surface (tops and faces):
        positive above the ground, negative in it. It is minus the largest depth of the point in a block's
        column, ``-max_i min(H_i - y, x - x_{i-1}, x_i - x)`` (the missing edge terms of the first and last
        block left out), whose boundary is the column's top and its two faces; above a block's top, away from
        higher neighbours, it is the height over the top (:func:`lcw.kernels.ground.clearance` computes the
        same in compiled code)."""
        return -max(
            (self._depth(i, x, top - y) for i, top in enumerate(self.heights) if i != skip), default=-math.inf
        )

    def within_stance_block(self, x: float, depth: float) -> float:
        """``depth`` (m), the stance block's own top term, limited by the distances of x (m) from the
        stance block's faces (:func:`lcw.kernels.ground.within_stance_block`)."""
        return self._depth(self.stance, x, depth)

    def contact(self, x: float, y: float, tolerance: float) -> tuple[str, int]:
        """What a swing foot at (x, y) (m, relative to the stance foot) on the ground's surface touches:
        ``("top", i)``, block i's top (the foot within ``tolerance`` of it, over it or on its corner), or
        ``("face", j)``, the vertical face at edge j (the foot there, below the higher block's top by more
        than ``tolerance``), or ``("none", -1)``: neither (farther from the ground than ``tolerance``)."""
        eps = 1e-9
        for j, e in enumerate(self.edges):
            if abs(x - e) <= eps:
                top = max(self.heights[j], self.heights[j + 1])
                if y < top - tolerance - eps:
                    return "face", j
                if abs(y - top) <= tolerance + eps:
                    return "top", j if self.heights[j] >= self.heights[j + 1] else j + 1
        i = self.block(x)
        if abs(y - self.heights[i]) <= tolerance + eps:
            return "top", i
        return "none", -1

    def kernel_args(self) -> np.ndarray:
        """``(n, stance block, edges..., heights...)`` for :mod:`lcw.kernels.ground`."""
        return np.array([float(len(self.edges)), float(self.stance), *self.edges, *self.heights])


__all__ = [
    "BLOCK_WIDTH",
    "BLOCK_WIDTH_RANGE",
    "FLAT",
    "MAX_HEIGHT",
    "MAX_ROUGHNESS",
    "MAX_STEP",
    "ROUGH_PER_STEP",
    "ROUGH_START",
    "Ground",
    "LocalGround",
    "rough_ground",
    "step_edges",
]
