"""The orbit the RHC aims at: the designed gait's, or the periodic orbit of the model it believes in.

The target S1^f of eq. (20) is the torso state just after impact on the designed orbit. Under a persistent
disturbance that orbit is not periodic for the plant, and returning to it each step asks for a non-zero
plan every step, often beyond the torque and friction bounds (a torso-mass error of -20 %, a few degrees of
slope). With :class:`BeliefOrbit` the controller aims instead at the periodic orbit of the same gait (step
angle, step time, end velocities) on the model its estimator believes in (:class:`lcw.rhc.ModelEstimator`):
whenever the belief has moved, at the first decision of a step (a target that moved mid-step would ask the
last decisions, whose levers are weak, for the whole change), :func:`lcw.gait.torso_orbit` follows the orbit by Newton from the last one
(by continuation through intermediate models when the belief moved too far for one Newton solve), and the
target, the post-impact state the look-ahead and the first guesses refer to, change with it. On the
plant's own model that orbit is walked with p = 0: the walk settles where the gait is periodic for the
plant, at the designed step length and period.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lcw.errors import GaitError, check_fields
from lcw.gait import Gait, torso_orbit
from lcw.planning.prediction import TorsoPredictor
from lcw.rhc.records import Belief


@dataclass(frozen=True)
class BeliefOrbit:
    """Aim at the gait's periodic orbit on the believed model (module doc).

    Attributes:
        slope_change: the orbit is followed again when the believed slope moved by more than this (rad), > 0.
            The walk settles onto the plant's orbit only to within what these leave out: 2e-3 rad leaves a
            post-impact torso error of 1.6e-3 on a 1 deg slope, 2e-4 rad one of 2.3e-4.
        mass_change: ... or the believed torso mass by more than this (kg), > 0. 0.005 kg left a target
            8.8e-4 rad/s off the believed model's orbit after a push the estimate briefly misread (with 12
            decisions per step); 0.001 kg leaves about 2e-4.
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


class OrbitTarget:
    """The orbit aimed at now: its pre-impact torso state, the target S1^f and the post-impact state.

    Args:
        gait: the designed gait (the orbit on the controller's own model).
        settings: :class:`BeliefOrbit`, or None to keep the designed orbit.
        model_torso_mass: the controller's model's torso mass (kg), the belief the designed orbit is for.
        predictor_for: ``(slope, torso mass) -> predictor`` on that model (for the continuation).

    Attributes:
        target: S1^f (rad, rad/s); q_plus, dq_plus: the post-impact state of the orbit.
        slope, torso_mass: the believed model the orbit belongs to.
        failures: how many times the orbit could not be followed (the last one found is kept).
    """

    def __init__(
        self,
        gait: Gait,
        settings: BeliefOrbit | None,
        model_torso_mass: float,
        predictor_for: Callable[[float, float], TorsoPredictor] | None = None,
    ) -> None:
        self.gait, self.settings, self.predictor_for = gait, settings, predictor_for
        self.x_minus = np.array([gait.q_minus[2], gait.dq_minus[2]])
        self.target = np.asarray(gait.torso_post, dtype=float)
        self.q_plus, self.dq_plus = gait.q_plus, gait.dq_plus
        self.slope, self.torso_mass = 0.0, float(model_torso_mass)
        self.failures = 0

    def follow(self, belief: Belief) -> bool:
        """Move to the orbit of the believed model if the belief moved enough; True if the orbit changed."""
        s = self.settings
        if s is None:
            return False
        if (
            abs(belief.slope - self.slope) <= s.slope_change
            and abs(belief.torso_mass - self.torso_mass) <= s.mass_change
        ):
            return False
        goal = np.array([belief.slope, belief.torso_mass])
        x_minus = self._reach(goal, belief.predictor)
        if x_minus is None:
            self.failures += 1
            return False
        g = self.gait
        imp = belief.predictor.impact(
            np.array([g.z2_final[0], g.z2_final[1], x_minus[0]]),
            np.array([g.dz2_final[0], g.dz2_final[1], x_minus[1]]),
        )
        self.x_minus, self.target = x_minus, np.array([imp.q_plus[2], imp.dq_plus[2]])
        self.q_plus, self.dq_plus = imp.q_plus, imp.dq_plus
        self.slope, self.torso_mass = belief.slope, belief.torso_mass
        return True

    def _reach(self, goal: np.ndarray, predictor: TorsoPredictor) -> np.ndarray | None:
        """x- of the orbit on the model ``goal`` = (slope, torso mass) (``predictor`` is on it), from the
        present orbit, through up to ``halvings`` halvings of the way; None if it cannot be followed."""
        s = self.settings
        start = np.array([self.slope, self.torso_mass])
        x = self.x_minus
        done, todo = start, [goal]
        while todo:
            aim = todo[-1]
            pred = predictor if aim is goal else self.predictor_for(float(aim[0]), float(aim[1]))
            try:
                x = torso_orbit(pred, self.gait.params, x, s.tolerance, s.max_iterations)[0]
            except GaitError:
                if self.predictor_for is None or len(todo) > s.halvings:
                    return None
                todo.append(0.5 * (done + aim))
                continue
            done = todo.pop()
        return x
