"""The cases of a sweep: what one run of a grid is, and the helpers that make one.

A case is a frozen dataclass of names and numbers (so that it pickles small and means the same on every
machine) with three methods:

- ``parameters()``: the flat record of its fields (:class:`CaseFields` writes it; a field with a
  ``columns()`` method, such as a :class:`lcw.controllers.ControllerRef`, becomes the columns that method
  gives: ``controller``, ``decisions``, ``overrides``);
- ``prepare()``: build what the case needs and what every other case of the process shares (the walker,
  the controller and its designed gait, the compiled kernels loaded), through per-process caches (those of
  :mod:`lcw.controllers.cache` for the walker and the controllers);
- ``run() -> dict``: the flat outcome record; it has a ``status`` ("walking", "slipped", "feasible", ...).

The engine (:mod:`lcw.sweeps.campaign`) adds the bookkeeping around it. A case holds no walker and no
controller: it names its controller by a :class:`lcw.controllers.ControllerRef`, which a worker process
builds once, on its own walker, and keeps for every later case.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterable
from typing import ClassVar, Protocol

import numpy as np


class Case(Protocol):
    """What the engine runs (module doc)."""

    kind: ClassVar[str]

    def parameters(self) -> dict: ...

    def prepare(self) -> None: ...

    def run(self) -> dict: ...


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
    """``parameters()`` of a dataclass case: its fields, each a column, but a field whose value has a
    ``columns()`` method (e.g. :class:`lcw.controllers.ControllerRef`) gives the columns that method
    returns."""

    def parameters(self) -> dict:
        out: dict = {}
        for f in dataclasses.fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            columns = getattr(value, "columns", None)
            out.update(columns() if callable(columns) else {f.name: value})
        return flat(out)


def grid(**axes: Iterable[object]) -> list[dict]:
    """Every combination of the axes' values, the last axis fastest: ``grid(a=(1, 2), b=(3, 4))`` is
    ``[{a: 1, b: 3}, {a: 1, b: 4}, {a: 2, b: 3}, {a: 2, b: 4}]``."""
    points: list[dict] = [{}]
    for name, values in axes.items():
        points = [{**p, name: v} for p in points for v in values]
    return points
