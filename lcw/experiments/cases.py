"""The cases of a sweep: what one run of a grid is, and what each process builds once for all its cases.

A case is a frozen dataclass of names and numbers (so that it pickles small and means the same on every
machine) with three methods:

- ``parameters()``: the flat record of its fields (:class:`CaseFields` writes it; a
  :class:`ControllerRef` field becomes the columns ``controller``, ``decisions``, ``overrides``);
- ``prepare()``: build what the case needs and what every other case of the process shares (the walker,
  the controller and its designed gait, the compiled kernels loaded), through the per-process caches of
  this module;
- ``run() -> dict``: the flat outcome record; it has a ``status`` ("walking", "slipped", "feasible", ...).

The engine (:mod:`lcw.experiments.campaign`) adds the bookkeeping around it. A case holds no walker and no
controller: a worker process builds the controller named by :class:`ControllerRef` once, on its own walker
(:func:`shared_walker`), and keeps it for every later case (:func:`clear_caches` empties the caches).
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Iterable
from dataclasses import dataclass, replace
from typing import ClassVar, Protocol

import numpy as np

from lcw.analysis.section import from_section
from lcw.errors import ControllerError
from lcw.experiments.registry import CONTROLLERS, ControllerSpec, controller
from lcw.gait import GaitParameters
from lcw.model.walker import Walker, load_walker
from lcw.sim import simulate


class Case(Protocol):
    """What the engine runs (module doc)."""

    kind: ClassVar[str]

    def parameters(self) -> dict: ...

    def prepare(self) -> None: ...

    def run(self) -> dict: ...


@functools.cache
def shared_walker() -> Walker:
    """The packaged walker, once per process."""
    return load_walker()


@dataclass(frozen=True)
class ControllerRef:
    """A controller of the registry by name (:func:`lcw.experiments.registry.controller`).

    Attributes:
        name: one of :data:`lcw.experiments.registry.CONTROLLERS`.
        decisions: N_c of an RHC (None: the profile's).
        overrides: ``"path=value"`` changes of its settings, in order.
    """

    name: str
    decisions: int | None = None
    overrides: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "overrides", tuple(str(o) for o in self.overrides))
        if not isinstance(self.name, str) or not self.name:
            raise ControllerError(f"a controller name is one of {', '.join(CONTROLLERS)}, got {self.name!r}")

    @classmethod
    def of(cls, spec: ControllerSpec) -> ControllerRef:
        """The reference that builds ``spec`` again by name. Raises :class:`lcw.errors.ControllerError` for a
        spec whose RHC walks a gait of its own (workers design the profile's default gait) or whose settings
        are not those of its name."""
        if spec.gait is not None and spec.gait.params != replace(GaitParameters(), limits=spec.limits):
            raise ControllerError(
                f"{spec.name} walks its own gait parameters {spec.gait.params}: a sweep builds its controllers "
                "by name, on the profile's default gait"
            )
        ref = cls(spec.name, spec.decisions, spec.overrides)
        if ref.spec().settings != spec.settings:
            raise ControllerError(
                f"{spec.name}'s settings are not those its name, N_c and overrides give: a sweep builds its "
                "controllers by name (add a profile to lcw.experiments.profiles.PROFILES for a new one)"
            )
        return ref

    def spec(self) -> ControllerSpec:
        """The controller on :func:`shared_walker`, built once per process (raises what
        :func:`lcw.experiments.registry.controller` raises for a bad name or override)."""
        return _spec(self)

    def warm(self) -> ControllerSpec:
        """:meth:`spec`, and once per process a step of it from its orbit guess, so that the compiled
        kernels its runs use are loaded (from Numba's cache) before the first case's time starts."""
        return _warm(self)

    def columns(self) -> dict:
        """Its table columns."""
        return {"controller": self.name, "decisions": self.decisions, "overrides": list(self.overrides)}


@functools.lru_cache(maxsize=64)
def _spec(ref: ControllerRef) -> ControllerSpec:
    return controller(ref.name, shared_walker(), decisions=ref.decisions, overrides=ref.overrides)


@functools.lru_cache(maxsize=64)
def _warm(ref: ControllerRef) -> ControllerSpec:
    spec = _spec(ref)
    walker = shared_walker()
    q, dq = from_section(spec.z_guess)
    simulate(walker, spec.build(walker), q, dq, 1)
    return spec


def clear_caches() -> None:
    """Forget the per-process walker and controllers (the next case builds them again)."""
    _warm.cache_clear()
    _spec.cache_clear()
    shared_walker.cache_clear()


def cache_size() -> int:
    """The controllers built and kept in this process."""
    return _spec.cache_info().currsize


def _plain(value: object) -> object:
    """A column value: numpy scalars as Python numbers, tuples and arrays as lists."""
    if isinstance(value, np.ndarray):
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def flat(record: dict) -> dict:
    """``record`` with plain column values (see :func:`_plain`)."""
    return {str(k): _plain(v) for k, v in record.items()}


class CaseFields:
    """``parameters()`` of a dataclass case: its fields, a :class:`ControllerRef` as its columns."""

    def parameters(self) -> dict:
        out: dict = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            out.update(value.columns() if isinstance(value, ControllerRef) else {f.name: value})
        return flat(out)


def grid(**axes: Iterable[object]) -> list[dict]:
    """Every combination of the axes' values, the last axis fastest: ``grid(a=(1, 2), b=(3, 4))`` is
    ``[{a: 1, b: 3}, {a: 1, b: 4}, {a: 2, b: 3}, {a: 2, b: 4}]``."""
    points: list[dict] = [{}]
    for name, values in axes.items():
        points = [{**p, name: v} for p in points for v in values]
    return points
