"""lcw: limit-cycle walking of a planar three-link telescopic-leg biped under receding-horizon control.

Subpackages, in the one direction their imports go (each imports only those above it):

- :mod:`lcw.kernels`: compiled point-mass arithmetic (dynamics, reference polynomial, control laws);
- :mod:`lcw.model`: the walker, eqs. (1)-(10): parameters, URDF, Pinocchio model, impact map;
- :mod:`lcw.sim`: the hybrid simulator (continuous dynamics, guard, reset map, two integrators);
- :mod:`lcw.planning`: the leg reference family (eqs. 14-15), its tracking (eq. 11), and the torso
  prediction (eqs. 16-19) with its two backends;
- :mod:`lcw.gait`: the designed gait, S1^f and S2^f of eq. (12), and its periodic orbit;
- :mod:`lcw.rhc`: the receding-horizon controller, eq. (20), built from composable parts;
- :mod:`lcw.baselines`: the HZD controller of Grizzle, Abba & Plestan (2001);
- :mod:`lcw.analysis`: Poincaré maps, basins, disturbances;
- :mod:`lcw.visualization`: figures and the MeshCat replay;
- :mod:`lcw.experiments`: the controller registry, named profiles, walks and the scripts' shared code.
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

__all__ = [
    "LIMITS",
    "PAPER",
    "RELABEL",
    "ControllerError",
    "FunctionController",
    "GaitError",
    "ImpactResult",
    "LcwError",
    "ModelError",
    "PhysicalLimits",
    "SimulationOptions",
    "SimulationResult",
    "StepMapError",
    "StepRecord",
    "Trajectory",
    "VelocityJump",
    "Walker",
    "WalkerParameters",
    "constrained_impact",
    "default_urdf_path",
    "load_walker",
    "passive",
    "relabel",
    "simulate",
]
