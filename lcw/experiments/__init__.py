"""Experiments: the controller registry (every controller by name), the named RHC profiles, complete walks
with their reports, and what the scripts share."""

from lcw.controllers import (
    CONTROLLERS,
    PROFILES,
    ControllerSpec,
    Profile,
    controller,
    profile,
    with_overrides,
)
from lcw.walks import Orbit, StepRow, WalkOptions, WalkReport, run_walk, walk_orbit

__all__ = [
    "CONTROLLERS",
    "PROFILES",
    "ControllerSpec",
    "Orbit",
    "Profile",
    "StepRow",
    "WalkOptions",
    "WalkReport",
    "controller",
    "profile",
    "run_walk",
    "walk_orbit",
    "with_overrides",
]
