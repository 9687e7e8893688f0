"""The gait: the targets S2^f and S1^f of eq. (12) and the periodic orbit they define."""

from lcw.gait.design import (
    DESIGN_PREDICTION,
    Gait,
    GaitParameters,
    base_reference_controller,
    design_gait,
    simulate_cycle,
    torso_orbit,
)

__all__ = [
    "DESIGN_PREDICTION",
    "Gait",
    "GaitParameters",
    "base_reference_controller",
    "design_gait",
    "simulate_cycle",
    "torso_orbit",
]
