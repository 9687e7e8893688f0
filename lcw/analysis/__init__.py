"""Analysis of a closed-loop gait, generic over the controller: the Poincaré map and its certificate, basins
of attraction, and disturbance rejection."""

from lcw.analysis.basin import BasinCell, BasinResult, basin_scan, run_cell
from lcw.analysis.poincare import (
    PeriodicOrbit,
    StepMap,
    find_fixed_point,
    jacobian,
    multipliers,
    run_from_section,
)
from lcw.analysis.section import (
    SECTION_NAMES,
    from_section,
    post_impact,
    section_error,
    to_section,
    torso_error,
    torso_section_error,
)

__all__ = [
    "SECTION_NAMES",
    "BasinCell",
    "BasinResult",
    "PeriodicOrbit",
    "StepMap",
    "basin_scan",
    "find_fixed_point",
    "from_section",
    "jacobian",
    "multipliers",
    "post_impact",
    "run_cell",
    "run_from_section",
    "section_error",
    "to_section",
    "torso_error",
    "torso_section_error",
]
