"""What the simulator asks of a controller, and of the law it hands over between two decisions."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lcw.errors import ControllerError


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


@dataclass(frozen=True)
class CheckInstants:
    """The instants between two decisions at which a controller looks at the walker, and what it looks for
    (:meth:`CheckingController.checks`): at ``times[j]`` it acts only if the legs are off the leg reference
    by more than ``thresholds[j]``, i.e. |z2 - z2_ref| > thresholds[j, 0] (rad) or |dz2 - dz2_ref| >
    thresholds[j, 1] (rad/s) for either leg (inf: it does not act there). The compiled integrator evaluates
    this at each instant itself and calls :meth:`Controller.update` only where it holds, so a check costs
    nothing while the walker is on plan; the steps it takes are those of one segment per instant.

    Attributes:
        times: the check instants (s), increasing, before ``until``.
        thresholds: (len(times), 2): the thresholds at each (rad, rad/s), >= 0 or inf.
        reference: the leg reference the legs are compared with: ``(coefficients (2, K), t0 s, eta s,
            fade s)`` of :func:`lcw.kernels.polynomial.reference_state`.
        until: the next instant the controller must be called at (s; its next decision instant).
    """

    times: np.ndarray
    thresholds: np.ndarray
    reference: tuple[np.ndarray, float, float, float]
    until: float

    def __post_init__(self) -> None:
        times = np.asarray(self.times, dtype=float)
        limits = np.asarray(self.thresholds, dtype=float)
        if times.ndim != 1 or not (
            times.size == 0
            or (np.isfinite(times).all() and (times[1:] > times[:-1]).all() and times[-1] < self.until)
        ):
            raise ControllerError(
                f"CheckInstants.times must be increasing finite times (s) before until = {self.until} s, "
                f"got {self.times!r}"
            )
        if limits.shape != (times.size, 2) or not (limits >= 0.0).all():
            raise ControllerError(
                f"CheckInstants.thresholds must be ({times.size}, 2) numbers >= 0 (rad, rad/s) or inf, "
                f"got {self.thresholds!r}"
            )
        ref = self.reference
        coefficients = np.asarray(ref[0], dtype=float) if isinstance(ref, tuple) and len(ref) == 4 else None
        if coefficients is None or coefficients.ndim != 2 or coefficients.shape[0] != 2:
            raise ControllerError(
                f"CheckInstants.reference must be (coefficients (2, K), t0 s, eta s, fade s), got {ref!r}"
            )
        if not ref[3] >= 0.0:
            raise ControllerError(
                f"CheckInstants: the reference's end fade must be in [0, inf] s, got {ref[3]!r} s"
            )
        if not (math.isfinite(ref[1]) and ref[2] > 0.0 and math.isfinite(self.until)):
            raise ControllerError(
                f"CheckInstants: the reference's t0 and until must be finite and its eta > 0 s, got t0 = "
                f"{ref[1]}, eta = {ref[2]}, until = {self.until}"
            )
        object.__setattr__(self, "times", times)
        object.__setattr__(self, "thresholds", limits)

    def kernel_args(self) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, float, float, float]]:
        """(times, thresholds, reference) for :func:`lcw.sim.dopri.integrate_segment_kernel`."""
        c, t0, eta, fade = self.reference
        return (
            np.ascontiguousarray(self.times, dtype=float),
            np.ascontiguousarray(self.thresholds, dtype=float),
            (np.ascontiguousarray(c, dtype=float), float(t0), float(eta), float(fade)),
        )


class CheckingController(LawController, Protocol):
    """A controller that checks the walker between decisions (e.g. the RHC with a
    :class:`lcw.rhc.PlanCheck`) and says what it checks for, so that the compiled integrator can pass the
    check instants where it would not act. A controller without :meth:`checks` is called at every instant
    :meth:`Controller.next_update` returns, as is the SciPy path."""

    def checks(self, t: float) -> CheckInstants | None:
        """The check instants after t (just after ``start_step``/``update``) up to the next instant the
        controller must be called at, with what it looks for at each; None: it must be called at every
        instant :meth:`Controller.next_update` returns. Read only with a law of a compiled form (:meth:`law`);
        the instants are those :meth:`Controller.next_update` would return one after the other."""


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
