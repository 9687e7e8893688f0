"""Physical parameters of the three-link telescopic-leg walker (section 6 of the seed paper).

The walker is the point-mass model of Westervelt et al. (2007) and Grizzle, Abba & Plestan (2001):
two legs of length ``r`` with a point mass ``m`` at mid-leg, a point mass ``MH`` at the hip and a torso
point mass ``MT`` at distance ``l`` from the hip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from lcw.errors import ModelError


@dataclass(frozen=True)
class WalkerParameters:
    """Point-mass parameters of the walker; units SI.

    Attributes:
        m: leg mass in kg, located at mid-leg (``r / 2`` from the hip); paper value 5 kg.
        MH: hip mass in kg; paper value 15 kg.
        MT: torso mass in kg at ``l`` from the hip along the torso; paper value 10 kg.
        r: nominal leg length in m (hip to point foot); paper value 1 m.
        l: distance hip to torso mass in m; paper value 0.5 m.
        g: gravity in m/s^2; 9.81.
    """

    m: float = 5.0
    MH: float = 15.0
    MT: float = 10.0
    r: float = 1.0
    l: float = 0.5
    g: float = 9.81

    def __post_init__(self) -> None:
        for name in ("m", "MH", "MT", "r", "l", "g"):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not math.isfinite(value):
                raise ModelError(f"walker parameter {name} must be a finite number, got {value!r}")
            if value <= 0.0:
                unit = {"r": "m", "l": "m", "g": "m/s^2"}.get(name, "kg")
                raise ModelError(f"walker parameter {name} must be > 0 {unit}, got {value!r} {unit}")

    @property
    def total_mass(self) -> float:
        """Total mass 2 m + MH + MT in kg (35 kg for the paper's walker)."""
        return 2.0 * self.m + self.MH + self.MT

    def replace(self, **changes: float) -> WalkerParameters:
        """A copy with some fields changed (validated again)."""
        values = {name: getattr(self, name) for name in ("m", "MH", "MT", "r", "l", "g")}
        values.update(changes)
        return WalkerParameters(**values)


PAPER = WalkerParameters()
"""The parameters of section 6 of the seed paper: m=5 kg, MT=10 kg, MH=15 kg, r=1 m, l=0.5 m."""


@dataclass(frozen=True)
class PhysicalLimits:
    """What the hardware and the ground allow, defined once and passed to every part that needs it.

    The gait design checks its orbit against these, the RHC plans within them (less its own margins,
    :mod:`lcw.rhc.constraints`), the leg tracking's feedback scaling keeps them
    (:class:`lcw.planning.TrackingLimits`), the simulator's contact checks use the ground's friction
    (:class:`lcw.sim.SimulationOptions`), and the reports count torques against the bound.

    Attributes:
        u_max: bound on each hip torque |u_j| (N m), > 0; 150 N m by default.
        mu: Coulomb friction coefficient of the ground, > 0; 0.8 by default.
    """

    u_max: float = 150.0
    mu: float = 0.8

    def __post_init__(self) -> None:
        for name, unit in (("u_max", "N m"), ("mu", "")):
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0.0):
                raise ModelError(f"PhysicalLimits.{name} must be a finite number > 0 {unit}, got {value!r}")


LIMITS = PhysicalLimits()
"""The default limits: |u| <= 150 N m, mu = 0.8."""

TORQUE_ROUND_OFF = 1e-12
"""Relative round-off allowed when a peak torque is judged against its bound: the leg tracking's feedback
scaling puts a saturated torque on the bound in exact arithmetic, a few 1e-14 N m above it in floating
point."""


def within_torque_limit(peak, limit):  # noqa: ANN001, ANN201 - floats or arrays alike
    """``peak <= limit`` up to :data:`TORQUE_ROUND_OFF` (N m; floats or numpy arrays)."""
    return peak <= limit * (1.0 + TORQUE_ROUND_OFF)
