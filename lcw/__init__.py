"""lcw: limit-cycle walking of a planar three-link telescopic-leg biped under receding-horizon control.

Subpackages, in the one direction their imports go (each imports only those above it):

- :mod:`lcw.kernels`: compiled point-mass arithmetic (dynamics, reference polynomial, control laws);
- :mod:`lcw.model`: the walker, eqs. (1)-(10): parameters, URDF, Pinocchio model, impact map;
- :mod:`lcw.sim`: the hybrid simulator (continuous dynamics, guard, reset map, two integrators);
- :mod:`lcw.engines`: other simulation engines (MuJoCo) for sim-to-sim checks;
- :mod:`lcw.planning`: the leg reference family (eqs. 14-15), its tracking (eq. 11), and the torso
  prediction (eqs. 16-19) with its two backends;
- :mod:`lcw.gait`: the designed gait, S1^f and S2^f of eq. (12), and its periodic orbit;
- :mod:`lcw.rhc`: the receding-horizon controller, eq. (20), built from composable parts;
- :mod:`lcw.baselines`: the HZD controller of Grizzle, Abba & Plestan (2001);
- :mod:`lcw.analysis`: Poincaré maps, basins, disturbances;
- :mod:`lcw.visualization`: figures and the MeshCat replay;
- :mod:`lcw.controllers`: every controller by name (the registry), the named RHC profiles, ``--set``
  overrides;
- :mod:`lcw.walks`: a complete walk of a controller and its report;
- :mod:`lcw.sweeps`: the sweep engine (cases in this process or on Dask, one Parquet row each), which knows
  no walker and no controller;
- :mod:`lcw.studies`: the studies on it (basin grids, gait scan, disturbance suite and comparison, speed,
  sim-to-sim);
- :mod:`lcw.cli`: what the scripts share (their options);
- :mod:`lcw.api`: the front door. Its names are attributes of ``lcw`` too, loaded on first use:
  ``lcw.controller(name, walker)``, ``lcw.run_walk(spec, walker, lcw.WalkOptions(...))``.
"""

from lcw.errors import ControllerError, GaitError, LcwError, ModelError, StepMapError
from lcw.model import (
    LIMITS,
    PAPER,
    RELABEL,
    ImpactResult,
    PhysicalLimits,
    Walker,
    WalkerParameters,
    constrained_impact,
    default_urdf_path,
    load_walker,
    relabel,
)
from lcw.sim import (
    FunctionController,
    SimulationOptions,
    SimulationResult,
    StepRecord,
    Trajectory,
    VelocityJump,
    passive,
    simulate,
)
from lcw.version import __version__ as __version__

_API = (
    "CONTROLLERS",
    "ControllerSpec",
    "Disturbances",
    "Push",
    "SensorNoise",
    "WalkOptions",
    "WalkReport",
    "controller",
    "run_walk",
)
"""The names of :mod:`lcw.api` not imported above: loaded with it on first use (:func:`__getattr__`), so that
``import lcw`` stays as light as the model and the simulator."""

__all__ = [
    "CONTROLLERS",
    "LIMITS",
    "PAPER",
    "RELABEL",
    "ControllerError",
    "ControllerSpec",
    "Disturbances",
    "FunctionController",
    "GaitError",
    "ImpactResult",
    "LcwError",
    "ModelError",
    "PhysicalLimits",
    "Push",
    "SensorNoise",
    "SimulationOptions",
    "SimulationResult",
    "StepMapError",
    "StepRecord",
    "Trajectory",
    "VelocityJump",
    "WalkOptions",
    "WalkReport",
    "Walker",
    "WalkerParameters",
    "constrained_impact",
    "controller",
    "default_urdf_path",
    "load_walker",
    "passive",
    "relabel",
    "run_walk",
    "simulate",
]


def __getattr__(name: str) -> object:
    """A name of :mod:`lcw.api` (:data:`_API`), imported on first use and kept."""
    if name not in _API:
        raise AttributeError(f"module 'lcw' has no attribute {name!r}")
    import lcw.api

    value = getattr(lcw.api, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *_API})
