"""What the simulator asks of a controller, and of the law it hands over between two decisions."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

import numpy as np


class Controller(Protocol):
    """What the simulator asks of a controller.

    ``torque`` must be a function of (t, q, dq) alone between two calls of ``update``/``start_step``.
    A controller may also hand over that function as a law (:class:`LawController`), and it may declare its
    switching surface as an attribute ``guard`` (a :class:`lcw.sim.hybrid.Guard`, read at the start of every
    step; without one the step ends when the swing foot reaches the ground, :class:`lcw.sim.FootContact`).
    """

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Called at the start of every step (t = 0 and just after each impact, relabeled state)."""

    def next_update(self, t: float) -> float | None:
        """Absolute time of the next decision instant strictly after t, or None."""

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        """Called at each decision instant returned by :meth:`next_update`."""

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u = (u1, u2) in N m."""


class CompiledLaw(Protocol):
    """The feedback law a controller follows between two decisions, as an object that owns both forms of it:
    the Python torque (the reference implementation, on the controller's Pinocchio model) and the arguments
    of its compiled kernel (:mod:`lcw.kernels.laws`), on the controller's point-mass model."""

    accuracy_factor: float
    """The compiled integrator holds the local error of its steps below this factor times the simulator's
    tolerances (the law's smoothness decides how much tighter than DOP853's it must be)."""

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u = (u1, u2) in N m."""

    def kernel_args(self) -> tuple | None:
        """``(controller model args, law args)`` for :func:`lcw.kernels.laws.closed_loop_rhs`, or None when
        the law has no compiled form (e.g. the controller's walker is not a point-mass walker)."""


class LawController(Controller, Protocol):
    """A controller that can hand its law over to the simulator (for the compiled integrator). Its ``torque``
    must be the law's: the compiled integrator evaluates the law's kernel, the SciPy path ``torque``."""

    def law(self, t: float) -> CompiledLaw | None:
        """The law ``torque`` follows from t (just after ``start_step``/``update``) until the next decision
        instant; None if there is none (the simulator then integrates ``torque`` by SciPy)."""


class FunctionController:
    """A controller given by a plain callback ``u(t, q, dq)`` (no decision instants).

    ``t`` is the time since the start of the current step (s).
    """

    def __init__(self, fn: Callable[[float, np.ndarray, np.ndarray], np.ndarray]) -> None:
        self.fn = fn
        self._t0 = 0.0

    def start_step(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        self._t0 = t

    def next_update(self, t: float) -> float | None:
        return None

    def update(self, t: float, q: np.ndarray, dq: np.ndarray) -> None:
        pass

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return np.asarray(self.fn(t - self._t0, q, dq), dtype=float)


def passive() -> FunctionController:
    """The zero-torque controller u = 0."""
    return FunctionController(lambda t, q, dq: np.zeros(2))
