"""The walker (eqs. 1-10): its parameters, its URDF, the Pinocchio model in the paper's coordinates, the
impact map, the single-support dynamics with their derivatives, and two independent implementations to
check them against (the closed-form model, and the point-mass layout the compiled kernels use); the
ground it walks on (:mod:`lcw.model.ground`: level, or blocks at their own heights); and the swing
telescope's retraction that keeps the swing foot clear (:mod:`lcw.model.telescope`)."""

from lcw.model.ground import FLAT, Ground, rough_ground, step_edges
from lcw.model.impact import RELABEL, ImpactResult, constrained_impact, relabel
from lcw.model.parameters import LIMITS, PAPER, PhysicalLimits, WalkerParameters
from lcw.model.walker import ContactForce, Walker, default_urdf_path, load_walker

__all__ = [
    "FLAT",
    "LIMITS",
    "PAPER",
    "RELABEL",
    "ContactForce",
    "Ground",
    "ImpactResult",
    "PhysicalLimits",
    "Walker",
    "WalkerParameters",
    "constrained_impact",
    "default_urdf_path",
    "load_walker",
    "relabel",
    "rough_ground",
    "step_edges",
]
