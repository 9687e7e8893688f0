"""The rimless wheel on random slopes: a walker whose step-to-step map is known in closed form (McGeer,
"Passive dynamic walking", IJRR 1990), metastable when every step's slope is drawn at random (Byl & Tedrake,
"Metastable walking machines", IJRR 2009). It is a :class:`lcw.analysis.mesh.StochasticStep`, and the
reference on which the metastability estimators are checked against each other.

A point mass on massless spokes of length l, 2 alpha apart, rolls down ground whose slope gamma (rad,
+ downhill) is drawn for every step from N(gamma_0, sigma^2). The state is omega, the stance spoke's
angular rate just after an impact (rad/s). A step on slope gamma starts with the stance spoke at
theta_s = gamma - alpha from the vertical and ends at theta_e = gamma + alpha; energy is conserved in
between, so the rate before the impact is ``omega_-^2 = omega^2 + (4 g / l) sin(alpha) sin(gamma)``, and the
impact (angular momentum about the new contact conserved) leaves ``omega' = cos(2 alpha) omega_-``. The
step falls (the wheel stops and rocks back) when it cannot climb to the highest point between theta_s and
theta_e: ``omega^2 <= (2 g / l) (cos(theta_top) - cos(theta_s))``, theta_top = min(max(0, theta_s),
theta_e). On a constant slope gamma > 0 the fixed point is ``omega*^2 = c^2 (4 g / l) sin(alpha) sin(gamma)
/ (1 - c^2)``, c = cos(2 alpha). The wheel never leaves the ground in this model (the rates stay far below
sqrt(g / l)).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from lcw.errors import MetastabilityError


@dataclass(frozen=True)
class RimlessWheel:
    """The rimless wheel on a slope drawn anew for every step (module doc).

    Attributes:
        leg: spoke length l (m), > 0.
        half_angle: alpha, half the angle between two spokes (rad), in (0, pi/4).
        slope: gamma_0, the mean slope (rad, + downhill), in (-pi/4, pi/4).
        slope_sigma: sigma, the standard deviation of the slope of a step (rad), >= 0.
        gravity: g (m/s^2), > 0.
    """

    leg: float = 1.0
    half_angle: float = math.pi / 8
    slope: float = 0.08
    slope_sigma: float = 0.02
    gravity: float = 9.81

    def __post_init__(self) -> None:
        checks = {
            "leg": self.leg > 0.0,
            "half_angle": 0.0 < self.half_angle < math.pi / 4,
            "slope": abs(self.slope) < math.pi / 4,
            "slope_sigma": self.slope_sigma >= 0.0,
            "gravity": self.gravity > 0.0,
        }
        for name, ok in checks.items():
            value = getattr(self, name)
            if not (ok and math.isfinite(value)):
                raise MetastabilityError(f"RimlessWheel.{name} out of range: {value!r}")

    def draw(self, rng: np.random.Generator) -> float:
        """The slope of one step (rad), from N(gamma_0, sigma^2)."""
        return float(rng.normal(self.slope, self.slope_sigma))

    def threshold(self, slope: float) -> float:
        """The smallest post-impact rate (rad/s) with which a step on ``slope`` does not fall."""
        start, end = slope - self.half_angle, slope + self.half_angle
        top = min(max(0.0, start), end)
        return math.sqrt(max(0.0, 2.0 * self.gravity / self.leg * (math.cos(top) - math.cos(start))))

    def rate_after(self, omega: float, slope: float) -> float | None:
        """The post-impact rate after one step on ``slope`` from post-impact rate ``omega`` (rad/s), or None
        if the step falls."""
        if not omega > self.threshold(slope):
            return None
        gain = 4.0 * self.gravity / self.leg * math.sin(self.half_angle) * math.sin(slope)
        return math.cos(2.0 * self.half_angle) * math.sqrt(omega * omega + gain)

    def step(self, state: ArrayLike, draw: float) -> np.ndarray | None:
        """:meth:`rate_after` on the state (omega,) and a step's slope (rad)."""
        omega = float(np.asarray(state, dtype=float).ravel()[0])
        after = self.rate_after(omega, float(draw))
        return None if after is None else np.array([after])

    def fixed_point(self, slope: float | None = None) -> float:
        """omega* (rad/s) on the constant ``slope`` (default gamma_0), which must be > 0."""
        gamma = self.slope if slope is None else slope
        if not gamma > 0.0:
            raise MetastabilityError(f"the rimless wheel has a fixed point on a downhill slope, got {gamma}")
        c2 = math.cos(2.0 * self.half_angle) ** 2
        gain = 4.0 * self.gravity / self.leg * math.sin(self.half_angle) * math.sin(gamma)
        return math.sqrt(c2 * gain / (1.0 - c2))


__all__ = ["RimlessWheel"]
