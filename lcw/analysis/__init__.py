"""Analysis of a closed-loop gait, generic over the controller: the Poincaré map and its certificate, basins
of attraction, disturbance rejection, and metastability under a stochastic disturbance (the mean first passage
time, :mod:`lcw.analysis.metastability`, on a mesh of the step-to-step state, :mod:`lcw.analysis.mesh`,
checked on :mod:`lcw.analysis.rimless_wheel`)."""

from lcw.analysis.basin import BasinCell, BasinResult, basin_scan, run_cell
from lcw.analysis.mesh import Mesh, MeshChain, chain_from_outcomes, sample_chain, sample_passages
from lcw.analysis.metastability import FallChain, PassageEstimate, first_passage
from lcw.analysis.poincare import (
    PeriodicOrbit,
    StepMap,
    find_fixed_point,
    jacobian,
    multipliers,
    run_from_section,
)
from lcw.analysis.rimless_wheel import RimlessWheel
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
    "FallChain",
    "Mesh",
    "MeshChain",
    "PassageEstimate",
    "PeriodicOrbit",
    "RimlessWheel",
    "StepMap",
    "basin_scan",
    "chain_from_outcomes",
    "first_passage",
    "find_fixed_point",
    "from_section",
    "jacobian",
    "multipliers",
    "post_impact",
    "run_cell",
    "run_from_section",
    "sample_chain",
    "sample_passages",
    "section_error",
    "to_section",
    "torso_error",
    "torso_section_error",
]
