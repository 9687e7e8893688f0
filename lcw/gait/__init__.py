"""The gait: the targets S2^f and S1^f of eq. (12), the periodic orbit they define, and the family of such
orbits over walking speed (:mod:`lcw.gait.family`), found by continuation (:mod:`lcw.gait.continuation`)."""

from lcw.gait.continuation import build_family
from lcw.gait.design import (
    DESIGN_PREDICTION,
    Gait,
    GaitParameters,
    Margins,
    base_reference_controller,
    design_gait,
    periodic_orbit,
    physical_problems,
    simulate_cycle,
    torso_orbit,
    verified,
)
from lcw.gait.family import PLANNING_MARGINS, FamilyMember, FamilySettings, GaitFamily, cost_of_transport
from lcw.gait.store import CACHE_ENV, cache_directory, family_path, gait_family

__all__ = [
    "CACHE_ENV",
    "PLANNING_MARGINS",
    "FamilyMember",
    "FamilySettings",
    "GaitFamily",
    "build_family",
    "cache_directory",
    "cost_of_transport",
    "family_path",
    "gait_family",
    "DESIGN_PREDICTION",
    "Gait",
    "GaitParameters",
    "Margins",
    "base_reference_controller",
    "design_gait",
    "periodic_orbit",
    "physical_problems",
    "simulate_cycle",
    "torso_orbit",
    "verified",
]
