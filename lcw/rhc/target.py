"""The orbit the RHC aims at: the designed gait's, or the periodic orbit of the model it believes in.

The target S1^f of eq. (20) is the torso state just after impact on the designed orbit. Under a persistent
disturbance that orbit is not periodic for the plant, and returning to it each step asks for a non-zero
plan every step, often beyond the torque and friction bounds (a torso-mass error of -20 %, a few degrees of
slope). With :class:`BeliefOrbit` the controller aims instead at the periodic orbit of the same gait (step
angle, step time, end velocities) on the model its estimators believe in: whenever the belief has moved, at
the first decision of a step (a target that moved mid-step would ask the last decisions, whose levers are
weak, for the whole change), :func:`lcw.gait.torso_orbit` follows the orbit by Newton from the last one (by
continuation through intermediate models when the belief moved too far for one Newton solve), and the
target, the post-impact state the look-ahead and the first guesses refer to, change with it. On the
plant's own model that orbit is walked with p = 0: the walk settles where the gait is periodic for the
plant, at the designed step length and period. A belief that comes back within the thresholds of the
controller's own model aims at the designed orbit again (a push the estimate briefly read as a slope leaves
no target behind off the designed orbit).

The orbit aimed at is a value (:class:`AimedOrbit`), part of the controller's state
(:class:`lcw.rhc.RHCState`): following the belief gives a new one.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lcw.errors import GaitError, check_fields
from lcw.gait import Gait, torso_orbit
from lcw.planning.prediction import TorsoPredictor
from lcw.rhc.records import Belief

PredictorFor = Callable[[float, float], TorsoPredictor]
"""``(slope rad, torso mass kg) -> the controller's prediction on that model``."""


@dataclass(frozen=True)
class AimedOrbit:
    """The orbit aimed at now.

    Attributes:
        gait: the designed gait (the orbit on the controller's own model).
        x_minus: its pre-impact torso state (rad, rad/s); target: S1^f, its post-impact torso state.
        q_plus, dq_plus: its post-impact state (rad, rad/s).
        slope, torso_mass: the believed model it belongs to (rad, kg).
        failures: how many times the orbit could not be followed (the last one found is kept).
        model_mass: the torso mass of the controller's own model (kg), on which ``gait`` is designed.
    """

    gait: Gait
    x_minus: np.ndarray
    target: np.ndarray
    q_plus: np.ndarray
    dq_plus: np.ndarray
    slope: float
    torso_mass: float
    failures: int = 0
    model_mass: float = math.nan

    @classmethod
    def designed(cls, gait: Gait, torso_mass: float) -> AimedOrbit:
        """The designed orbit of ``gait`` on the controller's model of torso mass ``torso_mass`` (kg)."""
        return cls(
            gait,
            np.array([gait.q_minus[2], gait.dq_minus[2]]),
            np.asarray(gait.torso_post, dtype=float),
            gait.q_plus,
            gait.dq_plus,
            0.0,
            float(torso_mass),
            model_mass=float(torso_mass),
        )

    @property
    def is_designed(self) -> bool:
        """The designed orbit itself: on the controller's own model (no slope, its torso mass)."""
        return self.slope == 0.0 and self.torso_mass == self.model_mass


@dataclass(frozen=True)
class BeliefOrbit:
    """Aim at the gait's periodic orbit on the believed model (module doc). Needs an estimator of the slope
    or the torso mass among :attr:`lcw.rhc.RHCSettings.estimators` and the compiled prediction backend.

    Attributes:
        slope_change: the orbit is followed again when the believed slope moved by more than this (rad), > 0.
            The walk settles onto the plant's orbit only to within what these leave out: 2e-3 rad leaves a
            post-impact torso error of 1.6e-3 on a 1 deg slope, 2e-4 rad one of 2.3e-4.
        mass_change: ... or the believed torso mass by more than this (kg), > 0. 0.005 kg left a target
            8.8e-4 rad/s off the believed model's orbit after a push the estimate briefly misread; 0.001 kg
            leaves about 2e-4.
        tolerance: Newton's tolerance on the fixed-point residual (rad, rad/s), > 0.
        max_iterations: Newton iterations at most per solve, >= 1.
        halvings: when a solve fails, the way from the last orbit's model to the believed one is halved up
            to this many times (continuation), >= 0.
    """

    slope_change: float = 2e-4
    mass_change: float = 0.001
    tolerance: float = 1e-9
    max_iterations: int = 8
    halvings: int = 3

    def __post_init__(self) -> None:
        checks = {
            "slope_change": self.slope_change > 0 and math.isfinite(self.slope_change),
            "mass_change": self.mass_change > 0 and math.isfinite(self.mass_change),
            "tolerance": self.tolerance > 0 and math.isfinite(self.tolerance),
            "max_iterations": isinstance(self.max_iterations, int) and self.max_iterations >= 1,
            "halvings": isinstance(self.halvings, int) and self.halvings >= 0,
        }
        check_fields(self, checks)

    def follow(self, orbit: AimedOrbit, belief: Belief, predictor_for: PredictorFor) -> AimedOrbit:
        """The orbit of the believed model if the belief moved enough from ``orbit``'s, else ``orbit`` itself
        (also when it cannot be followed: then with one more failure); the designed orbit when the belief is
        back within ``slope_change`` and ``mass_change`` of the controller's own model (a push the estimate
        briefly misread leaves no target off the designed orbit behind). ``predictor_for`` gives the
        prediction on an intermediate model of the continuation."""
        home = abs(belief.slope) <= self.slope_change
        if home and abs(belief.torso_mass - orbit.model_mass) <= self.mass_change:
            return orbit if orbit.is_designed else AimedOrbit.designed(orbit.gait, orbit.model_mass)
        moved_slope = abs(belief.slope - orbit.slope) > self.slope_change
        if not moved_slope and abs(belief.torso_mass - orbit.torso_mass) <= self.mass_change:
            return orbit
        goal = np.array([belief.slope, belief.torso_mass])
        x_minus = self._reach(orbit, goal, belief.predictor, predictor_for)
        if x_minus is None:
            return dataclasses.replace(orbit, failures=orbit.failures + 1)
        g = orbit.gait
        imp = belief.predictor.impact(
            np.array([g.z2_final[0], g.z2_final[1], x_minus[0]]),
            np.array([g.dz2_final[0], g.dz2_final[1], x_minus[1]]),
        )
        return dataclasses.replace(
            orbit,
            x_minus=x_minus,
            target=np.array([imp.q_plus[2], imp.dq_plus[2]]),
            q_plus=imp.q_plus,
            dq_plus=imp.dq_plus,
            slope=belief.slope,
            torso_mass=belief.torso_mass,
        )

    def _reach(
        self, orbit: AimedOrbit, goal: np.ndarray, predictor: TorsoPredictor, predictor_for: PredictorFor
    ) -> np.ndarray | None:
        """x- of the orbit on the model ``goal`` = (slope, torso mass) (``predictor`` is on it), from
        ``orbit``, through up to ``halvings`` halvings of the way; None if it cannot be followed."""
        start = np.array([orbit.slope, orbit.torso_mass])
        x = orbit.x_minus
        done, todo = start, [goal]
        while todo:
            aim = todo[-1]
            pred = predictor if aim is goal else predictor_for(float(aim[0]), float(aim[1]))
            try:
                x = torso_orbit(pred, orbit.gait.params, x, self.tolerance, self.max_iterations)[0]
            except GaitError:
                if len(todo) > self.halvings:
                    return None
                todo.append(0.5 * (done + aim))
                continue
            done = todo.pop()
        return x
