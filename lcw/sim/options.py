"""Settings of a simulation, and the velocity jumps (pushes) it applies."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lcw.errors import DisturbanceError
from lcw.model.ground import FLAT, Ground
from lcw.model.parameters import LIMITS

INTEGRATORS = ("auto", "scipy", "compiled")
"""Values of :attr:`SimulationOptions.integrator`."""

JUMP_POINTS = ("torso", "hip")
"""The walker's points a :class:`VelocityJump` with an impulse may act on."""


@dataclass(frozen=True)
class VelocityJump:
    """An instantaneous change of the generalized velocity during single support (e.g. a push).

    Attributes:
        step: index of the step during which it acts (0 for the first).
        time: time after that step's start (s), > 0; it does not act if the step has ended before.
        apply: ``(q, dq) -> dq_new`` (rad, rad/s); the configuration does not change.
        point, impulse: what the jump is, for an engine that does not jump velocities but applies forces
            (:mod:`lcw.engines.mujoco_pushes`): an impulse ``(P_x, P_y)`` (N s, in the plant's frame) on the
            walker's ``point``, one of :data:`JUMP_POINTS` ("torso": the torso mass, "hip": the hip); both
            None (default) for a jump that is only its ``apply``. lcw's simulator uses ``apply`` alone.

    Raises :class:`lcw.errors.DisturbanceError` (field "pushes") for a point without its impulse or the other
    way round, an unknown point, or an impulse that is not two finite numbers.
    """

    step: int
    time: float
    apply: Callable[[np.ndarray, np.ndarray], np.ndarray]
    point: str | None = None
    impulse: tuple[float, float] | None = None

    def __post_init__(self) -> None:
        if (self.point is None) != (self.impulse is None):
            raise DisturbanceError(
                "a velocity jump needs both its point and its impulse, or neither", "pushes"
            )
        if self.impulse is None:
            return
        if self.point not in JUMP_POINTS:
            raise DisturbanceError(
                f"a velocity jump's point must be one of {', '.join(JUMP_POINTS)}, got {self.point!r}",
                "pushes",
            )
        impulse = np.asarray(self.impulse, dtype=float)
        if impulse.shape != (2,) or not np.all(np.isfinite(impulse)):
            raise DisturbanceError(
                f"a velocity jump's impulse must be two finite numbers (N s), got {self.impulse!r}", "pushes"
            )
        object.__setattr__(self, "impulse", (float(impulse[0]), float(impulse[1])))


@dataclass(frozen=True)
class SimulationOptions:
    """Settings of :func:`simulate`.

    Attributes:
        rtol, atol: DOP853 tolerances (relative; absolute in rad and rad/s).
        sample_dt: spacing (s) of the recorded trajectory, also where contact forces are checked.
        max_step_time: a step with no impact after this long (s) ends the run as "no_impact".
        mu: friction coefficient of the ground (stance and impulse), default :data:`lcw.model.LIMITS`'s.
        min_hip_height: the run ends as "fell" when the hip drops below this height (m).
        check_contact: end the run when the normal force is < 0 ("lifted_off") or |F_t/F_n| > mu
            ("slipped"), and when the trailing foot does not lift off at impact ("no_liftoff").
        jumps: velocity jumps (pushes) applied at given times of given steps; default none. The
            integration stops at each, the velocity is replaced, and the controller is not called (it
            sees the new state through ``torque`` and at its next decision instant).
        integrator: "scipy": every segment by SciPy's DOP853 on the controller's ``torque`` and the
            Pinocchio model; "compiled": every segment by :mod:`lcw.sim.dopri` (the controller must hand
            over a law with kernel arguments for every segment, :class:`lcw.sim.LawController`, and the
            plant must be a point-mass walker, :func:`lcw.model.point_mass.point_mass_model`, else
            :class:`lcw.errors.ControllerError` / :class:`lcw.errors.ModelError`); "auto" (default):
            compiled for the segments whose law the controller hands over, when the plant is a point-mass
            walker, SciPy otherwise. Both take ``rtol`` and ``atol`` (the compiled path holds its local
            error to the law's ``accuracy_factor`` times them, which makes the two about equally accurate)
            and have the same events and samples.
        ground: the ground (:class:`lcw.model.ground.Ground`; default lcw's level ground): the swing foot
            meets it under it, and a swing foot that strikes a block's vertical face ends the run as
            "tripped" (:mod:`lcw.sim.blocks`). The initial stance foot stands at world x = 0, on the block
            there.
    """

    rtol: float = 1e-10
    atol: float = 1e-10
    sample_dt: float = 0.002
    max_step_time: float = 3.0
    mu: float = LIMITS.mu
    min_hip_height: float = 0.5
    check_contact: bool = True
    jumps: tuple[VelocityJump, ...] = ()
    integrator: str = "auto"
    ground: Ground = FLAT

    def __post_init__(self) -> None:
        if self.integrator not in INTEGRATORS:
            raise ValueError(
                f"SimulationOptions.integrator must be one of {', '.join(INTEGRATORS)}, "
                f"got {self.integrator!r}"
            )
        if not isinstance(self.ground, Ground):
            raise ValueError(
                f"SimulationOptions.ground must be a lcw.model.ground.Ground, got {self.ground!r}"
            )
        checks = {
            "rtol": self.rtol > 0,
            "atol": self.atol > 0,
            "sample_dt": self.sample_dt > 0,
            "max_step_time": self.max_step_time > 0,
            "mu": self.mu >= 0,
            "min_hip_height": self.min_hip_height >= 0,
        }
        for name, ok in checks.items():
            if not ok or not math.isfinite(getattr(self, name)):
                raise ValueError(
                    f"SimulationOptions.{name} must be a positive finite number, got {getattr(self, name)}"
                )
