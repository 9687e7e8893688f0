"""What a walk is besides its controller: the steps, the torso's perturbation at the start, the convergence
tolerance and the disturbances (:class:`WalkOptions`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lcw.analysis.disturbances import Disturbances
from lcw.errors import ControllerError


@dataclass(frozen=True)
class WalkOptions:
    """The run besides the controller.

    Attributes:
        steps: number of steps to simulate, >= 1.
        torso_offset: added to the orbit's post-impact torso angle (rad), |offset| < 1.
        torso_rate: added to the orbit's post-impact torso rate (rad/s).
        tolerance: torso error below which a step counts as converged (rad and rad/s), > 0.
        disturbances: what disturbs the run (:class:`lcw.analysis.disturbances.Disturbances`; default none).
    """

    steps: int = 20
    torso_offset: float = 0.03
    torso_rate: float = 0.2
    tolerance: float = 1e-3
    disturbances: Disturbances = field(default_factory=Disturbances)

    def __post_init__(self) -> None:
        if not isinstance(self.steps, int) or self.steps < 1:
            raise ControllerError(f"steps must be an integer >= 1, got {self.steps}")
        for name in ("torso_offset", "torso_rate"):
            if not math.isfinite(getattr(self, name)):
                raise ControllerError(f"{name} must be finite, got {getattr(self, name)}")
        if abs(self.torso_offset) >= 1.0:
            raise ControllerError(
                f"torso offset {self.torso_offset} rad is not a perturbation (|offset| < 1 rad)"
            )
        if not (self.tolerance > 0 and math.isfinite(self.tolerance)):
            raise ControllerError(f"tolerance must be > 0, got {self.tolerance}")
        if not isinstance(self.disturbances, Disturbances):
            raise ControllerError(f"disturbances must be a Disturbances, got {self.disturbances!r}")
