"""A complete walk and its report: :func:`run_walk` walks a controller of :mod:`lcw.controllers` from its
periodic orbit (:func:`walk_orbit`, :class:`Orbit`) with the torso perturbed and the disturbances of its
:class:`WalkOptions`, and gives its :class:`WalkReport` (a :class:`StepRow` per step, the JSON, the summary,
what the figures need); the torso error of each step at the section after its impact
(:func:`section_error`)."""

from lcw.walks.options import WalkOptions
from lcw.walks.orbit import Orbit, walk_orbit
from lcw.walks.report import StepRow, WalkReport
from lcw.walks.walk import impact_rotation, run_walk, section_error

__all__ = [
    "Orbit",
    "StepRow",
    "WalkOptions",
    "WalkReport",
    "impact_rotation",
    "run_walk",
    "section_error",
    "walk_orbit",
]
