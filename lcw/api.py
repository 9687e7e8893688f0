"""The front door of lcw: a walker, a controller by name, a walk and its report, the disturbances of a walk,
and the simulator itself.

::

    import lcw

    walker = lcw.load_walker()                 # the packaged robots/threelink.urdf
    spec = lcw.controller("default", walker)   # or "rhc", "hzd": lcw.CONTROLLERS
    report = lcw.run_walk(spec, walker, lcw.WalkOptions(steps=10))
    print(report.summary())

Every name here is also an attribute of the package ``lcw``, loaded on first use (``import lcw`` alone does
not load the controllers).
"""

from lcw.analysis.disturbances import Disturbances, Push, SensorNoise
from lcw.controllers import CONTROLLERS, ControllerSpec, controller
from lcw.model import load_walker
from lcw.sim import simulate
from lcw.walks import WalkOptions, WalkReport, run_walk

__all__ = [
    "CONTROLLERS",
    "ControllerSpec",
    "Disturbances",
    "Push",
    "SensorNoise",
    "WalkOptions",
    "WalkReport",
    "controller",
    "load_walker",
    "run_walk",
    "simulate",
]
