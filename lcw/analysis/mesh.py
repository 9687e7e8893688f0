"""A mesh of the step-to-step state, and the Markov chain of a stochastic step map on it (Saglam & Byl, ICRA
2013): from every mesh point, draws of one step under the disturbance; each outcome snapped to its mesh cell
or to the fall; the counts make a :class:`lcw.analysis.metastability.FallChain`.

Generic over the walker and the disturbance. A stochastic step map is two functions
(:class:`StochasticStep`): ``draw(rng)``, one step's random disturbance, and ``step(x, draw)``, the state
after one step from x under that draw, or None for a fall. :func:`sample_chain` and :func:`sample_passages`
run such a map in this process (for cheap maps such as :class:`lcw.analysis.rimless_wheel.RimlessWheel`);
a walker's steps are expensive and run as the cases of a sweep (:mod:`lcw.studies.mfpt`), whose
outcomes :func:`chain_from_outcomes` assembles the same way.

A :class:`Mesh` is a regular grid in d mesh coordinates ``a``, placed in the state space by
``x = origin + basis @ a``: the identity for a mesh of the state itself, or a few directions of a larger
state (the state's other directions are then left out: an outcome is snapped by its weighted least-squares
coordinates, and :attr:`MeshChain.residual` says how much of the outcomes that leaves out).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
from numpy.typing import ArrayLike

from lcw.analysis.metastability import FallChain, PassageEstimate, first_passage
from lcw.errors import MetastabilityError

OUTSIDE = ("nearest", "fall")
"""What becomes of an outcome outside the mesh: snapped to the nearest cell on its edge, or a fall."""


class Mesh:
    """A regular grid in mesh coordinates, placed in the state space (module doc).

    Args:
        axes: the grid values of each mesh coordinate, each strictly increasing (at least one axis, at least
            one value on each).
        origin: the state of mesh coordinates 0 (default zeros).
        basis: the state-space direction of each mesh coordinate, a (state size) x d matrix of independent
            columns (default the identity: the mesh coordinates are the state).
        scale: the state coordinates' scales (positive), by which an outcome's distance to the mesh is
            measured when it is snapped (default ones).

    Points are numbered in C order, the last axis fastest.
    """

    def __init__(
        self,
        axes: Sequence[ArrayLike],
        origin: ArrayLike | None = None,
        basis: ArrayLike | None = None,
        scale: ArrayLike | None = None,
    ) -> None:
        grids = []
        for i, axis in enumerate(axes):
            v = np.asarray(axis, dtype=float).ravel()
            if v.size < 1 or not np.all(np.isfinite(v)) or np.any(np.diff(v) <= 0.0):
                raise MetastabilityError(f"mesh axis {i} must be finite, strictly increasing values")
            grids.append(v)
        if not grids:
            raise MetastabilityError("a mesh needs at least one axis")
        d = len(grids)
        B = np.eye(d) if basis is None else np.asarray(basis, dtype=float)
        if B.ndim != 2 or B.shape[1] != d or B.shape[0] < d or not np.all(np.isfinite(B)):
            raise MetastabilityError(f"the mesh basis must be a (state size) x {d} matrix, got {B.shape}")
        o = np.zeros(B.shape[0]) if origin is None else np.asarray(origin, dtype=float).ravel()
        s = np.ones(B.shape[0]) if scale is None else np.asarray(scale, dtype=float).ravel()
        if o.shape != (B.shape[0],) or not np.all(np.isfinite(o)):
            raise MetastabilityError(f"the mesh origin must be {B.shape[0]} finite numbers")
        if s.shape != (B.shape[0],) or not np.all(np.isfinite(s)) or s.min() <= 0.0:
            raise MetastabilityError(f"the mesh scale must be {B.shape[0]} positive numbers")
        if np.linalg.matrix_rank(B / s[:, None]) < d:
            raise MetastabilityError("the mesh basis must have independent columns")
        self.axes = tuple(grids)
        self.origin, self.basis, self.scale = o, B, s
        self._project = np.linalg.pinv(B / s[:, None]) / s[None, :]
        self.shape = tuple(v.size for v in grids)

    @property
    def size(self) -> int:
        """The number of mesh points."""
        return int(np.prod(self.shape))

    @property
    def dim(self) -> int:
        """d, the number of mesh coordinates."""
        return len(self.axes)

    @classmethod
    def regular(
        cls,
        half_widths: Sequence[float],
        points: Sequence[int],
        origin: ArrayLike | None = None,
        basis: ArrayLike | None = None,
        scale: ArrayLike | None = None,
        lows: Sequence[float] | None = None,
    ) -> Mesh:
        """``points[i]`` evenly spaced values on each axis, from -half_widths[i] to +half_widths[i] (or from
        ``lows[i]`` to ``lows[i] + 2 half_widths[i]``); one point: the axis' centre."""
        if len(half_widths) != len(points) or (lows is not None and len(lows) != len(points)):
            raise MetastabilityError("one half width and one number of points per mesh axis")
        axes = []
        for i, (w, n) in enumerate(zip(half_widths, points, strict=True)):
            if not (isinstance(n, (int, np.integer)) and n >= 1) or not (np.isfinite(w) and w > 0.0):
                raise MetastabilityError(
                    f"mesh axis {i}: points must be an integer >= 1 and the half width > 0, got {n}, {w}"
                )
            low = -w if lows is None else lows[i]
            axes.append(np.array([low + w]) if n == 1 else np.linspace(low, low + 2.0 * w, int(n)))
        return cls(axes, origin, basis, scale)

    def coordinates(self) -> np.ndarray:
        """The mesh coordinates of every point, (size, d)."""
        grids = np.meshgrid(*self.axes, indexing="ij")
        return np.stack([g.ravel() for g in grids], axis=1)

    def points(self) -> np.ndarray:
        """The state of every point, (size, state size)."""
        return self.origin + self.coordinates() @ self.basis.T

    def project(self, states: ArrayLike) -> np.ndarray:
        """The mesh coordinates of states (the weighted least-squares fit in the basis), (k, d)."""
        x = np.atleast_2d(np.asarray(states, dtype=float))
        return (x - self.origin) @ self._project.T

    def snap(self, states: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """(index of the nearest mesh point, whether the state lies outside the mesh) for each state: the
        nearest grid value on each axis; outside when beyond an edge value by more than half the spacing
        there (an axis of one value has no outside)."""
        a = self.project(states)
        index = np.zeros((a.shape[0], self.dim), dtype=np.int64)
        outside = np.zeros(a.shape[0], dtype=bool)
        for i, v in enumerate(self.axes):
            index[:, i] = np.searchsorted(0.5 * (v[1:] + v[:-1]), a[:, i])
            if v.size > 1:
                below = a[:, i] < v[0] - 0.5 * (v[1] - v[0])
                above = a[:, i] > v[-1] + 0.5 * (v[-1] - v[-2])
                outside |= below | above
        return np.ravel_multi_index(tuple(index.T), self.shape), outside

    def residual(self, states: ArrayLike) -> np.ndarray:
        """The scaled distance of each state from the mesh's span, |(x - origin - basis a) / scale|."""
        x = np.atleast_2d(np.asarray(states, dtype=float))
        fit = self.origin + self.project(x) @ self.basis.T
        return np.linalg.norm((x - fit) / self.scale, axis=1)


@dataclass(frozen=True)
class MeshChain:
    """The chain of a stochastic step map on a mesh (:func:`chain_from_outcomes`).

    Attributes:
        mesh: the mesh; chain: the :class:`lcw.analysis.metastability.FallChain` (state i: mesh point i;
            the last state: the fall).
        draws, falls, outside: per mesh point, the steps drawn, how many fell, how many ended outside the
            mesh (snapped or counted as falls, as ``outside_rule`` says).
        outside_rule: one of :data:`OUTSIDE`.
        residual: the root mean square of the outcomes' scaled distance from the mesh's span over that of
            their distance from its origin (0: the mesh's directions hold all of the outcomes).
    """

    mesh: Mesh
    chain: FallChain
    draws: np.ndarray
    falls: np.ndarray
    outside: np.ndarray
    outside_rule: str
    residual: float

    def as_dict(self) -> dict:
        """JSON-ready: the mesh's shape, the counts and the chain's numbers."""
        return {
            "mesh_shape": list(self.mesh.shape),
            "draws": int(self.draws.sum()),
            "falls": int(self.falls.sum()),
            "outside": int(self.outside.sum()),
            "outside_rule": self.outside_rule,
            "residual": self.residual,
            **self.chain.as_dict(),
        }


def chain_from_outcomes(
    mesh: Mesh, outcomes: Sequence[Sequence[ArrayLike | None]], outside: str = "nearest"
) -> MeshChain:
    """The chain of the outcomes of steps from each mesh point: ``outcomes[i]`` holds, for each step drawn
    from mesh point i, the state it ended in, or None for a fall. Transition i -> j has the fraction of
    point i's outcomes that snap to point j (:meth:`Mesh.snap`), i -> fall that of its falls (and, with
    ``outside="fall"``, of its outcomes outside the mesh). Every point needs at least one outcome."""
    if outside not in OUTSIDE:
        raise MetastabilityError(f"outside must be one of {', '.join(OUTSIDE)}, got {outside!r}")
    if len(outcomes) != mesh.size:
        raise MetastabilityError(f"outcomes: one list per mesh point ({mesh.size}), got {len(outcomes)}")
    n = mesh.size
    T = np.zeros((n + 1, n + 1))
    T[n, n] = 1.0
    draws, falls, out = np.zeros(n, np.int64), np.zeros(n, np.int64), np.zeros(n, np.int64)
    landed: list[np.ndarray] = []
    width = mesh.basis.shape[0]
    for i, row in enumerate(outcomes):
        states = [s for s in row if s is not None]
        draws[i], falls[i] = len(row), len(row) - len(states)
        if not row:
            raise MetastabilityError(f"mesh point {i} has no outcome: every point needs a step drawn")
        if falls[i]:
            T[i, n] += falls[i] / draws[i]
        if not states:
            continue
        x = np.asarray(states, dtype=float).reshape(len(states), -1)
        if x.shape[1] != width or not np.all(np.isfinite(x)):
            raise MetastabilityError(f"outcomes of mesh point {i} must be finite states of size {width}")
        index, beyond = mesh.snap(x)
        out[i] = int(beyond.sum())
        if outside == "fall":
            T[i, n] += out[i] / draws[i]
            index = index[~beyond]
        np.add.at(T[i], index, 1.0 / draws[i])
        landed.append(x)
    residual = 0.0
    if landed:
        x = np.concatenate(landed)
        spread = np.linalg.norm((x - mesh.origin) / mesh.scale, axis=1)
        total = float(np.sqrt(np.mean(spread**2)))
        residual = float(np.sqrt(np.mean(mesh.residual(x) ** 2))) / total if total > 0.0 else 0.0
    return MeshChain(mesh, FallChain(T), draws, falls, out, outside, residual)


class StochasticStep(Protocol):
    """A stochastic step-to-step map (module doc)."""

    def draw(self, rng: np.random.Generator) -> Any:
        """One step's random disturbance."""
        ...

    def step(self, state: np.ndarray, draw: Any) -> np.ndarray | None:
        """The state after one step from ``state`` under ``draw``, or None if the step falls."""
        ...


def _check_count(value: int, name: str) -> None:
    if not (isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1):
        raise MetastabilityError(f"{name} must be an integer >= 1, got {value!r}")


def sample_chain(
    model: StochasticStep, mesh: Mesh, draws: int, seed: int = 0, outside: str = "nearest"
) -> MeshChain:
    """The chain of ``model`` on ``mesh`` from ``draws`` steps drawn from every mesh point, in this process
    (one generator of ``seed`` for all the draws, point after point)."""
    _check_count(draws, "draws")
    rng = np.random.default_rng(seed)
    outcomes = [[model.step(x, model.draw(rng)) for _ in range(draws)] for x in mesh.points()]
    return chain_from_outcomes(mesh, outcomes, outside)


def sample_passages(
    model: StochasticStep, start: ArrayLike, walks: int, length: int, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """``walks`` walks of ``model`` from ``start``, each up to ``length`` steps, in this process: (the steps
    each completed, whether it then fell), for :func:`lcw.analysis.metastability.first_passage`."""
    _check_count(walks, "walks")
    _check_count(length, "length")
    rng = np.random.default_rng(seed)
    walked = np.zeros(walks, dtype=np.int64)
    fell = np.zeros(walks, dtype=bool)
    x0 = np.asarray(start, dtype=float)
    for w in range(walks):
        x: np.ndarray | None = x0
        k = 0
        while k < length:
            assert x is not None  # a fall ends the walk below
            x = model.step(x, model.draw(rng))
            if x is None:
                fell[w] = True
                break
            k += 1
        walked[w] = k
    return walked, fell


def passage_estimate(
    model: StochasticStep, start: ArrayLike, walks: int, length: int, seed: int = 0, confidence: float = 0.95
) -> PassageEstimate:
    """:func:`lcw.analysis.metastability.first_passage` of :func:`sample_passages`."""
    walked, fell = sample_passages(model, start, walks, length, seed)
    return first_passage(walked, fell, confidence)


__all__ = [
    "OUTSIDE",
    "Mesh",
    "MeshChain",
    "StochasticStep",
    "chain_from_outcomes",
    "passage_estimate",
    "sample_chain",
    "sample_passages",
]
