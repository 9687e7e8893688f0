"""The periodic orbit a walk starts on and is measured against (:class:`Orbit`): the RHC's designed gait, or
the HZD's own fixed point found by Newton (:func:`walk_orbit`)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from lcw.analysis.section import to_section
from lcw.controllers import ControllerSpec
from lcw.model.walker import Walker
from lcw.sim import Trajectory, simulate


@dataclass(frozen=True)
class Orbit:
    """The periodic orbit a walk is started on and measured against.

    Attributes:
        z: its post-impact section state (rad, rad/s); cycle: one period of it (time from 0), or None;
        period: its step duration (s); speed: its walking speed, step length / period (m/s).
    """

    z: np.ndarray
    cycle: Trajectory | None
    period: float
    speed: float = math.nan

    @property
    def step_angle(self) -> float:
        """Its step angle alpha (rad), the stance angle at its touchdowns: its post-impact stance angle is
        -alpha (the legs relabeled by eq. 8, q1 + q2 = 0)."""
        return float(-self.z[0])

    @property
    def torso_target(self) -> np.ndarray:
        """The post-impact torso state (q3, dq3) (rad, rad/s)."""
        return np.array([self.z[1], self.z[4]])

    def torso_advance(self, rotation: float) -> np.ndarray:
        """How far the torso state (q3, dq3) moves on the orbit from its post-impact state while the stance
        leg turns by ``rotation`` (rad) (rad, rad/s; :meth:`lcw.sim.Trajectory.torso_advance` of
        :attr:`cycle`, zero without one)."""
        return np.zeros(2) if self.cycle is None else self.cycle.torso_advance(rotation)


def walk_orbit(spec: ControllerSpec, walker: Walker) -> Orbit:
    """The orbit the controller walks on ``walker``: the RHC's designed gait, or the HZD's own fixed point."""
    if spec.gait is not None:
        g = spec.gait
        return Orbit(
            to_section(g.q_plus, g.dq_plus),
            g.cycle,
            g.step_time,
            2.0 * walker.params.r * math.sin(g.params.step_angle) / g.step_time,
        )
    orbit = spec.orbit(walker)
    cycle = simulate(walker, spec.build(walker), orbit.q_post, orbit.dq_post, 1).trajectory
    return Orbit(orbit.z, cycle, orbit.period, orbit.speed)
