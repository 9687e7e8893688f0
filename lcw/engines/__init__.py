"""Simulation engines other than lcw's own rigid simulator, for sim-to-sim checks of the controllers:
MuJoCo (``pip install -e ".[mujoco]"``), with compliant contacts, finite-time impacts, a friction cone,
sphere feet and telescopes that really retract.

:mod:`lcw.engines.mujoco_model` builds the MuJoCo model from the walker's URDF and checks it against
lcw's model; :mod:`lcw.engines.mujoco_engine` runs any :class:`lcw.sim.Controller` on it and produces the
same :class:`lcw.sim.SimulationResult` as :func:`lcw.sim.simulate`, reading the feet's contacts through
:mod:`lcw.engines.mujoco_contacts`; :mod:`lcw.engines.impact_law` sets the hip torques while MuJoCo's finite
impact lasts; :mod:`lcw.engines.mujoco_pushes` applies pushes as forces over a short window. Importing this
package does not import MuJoCo; building a model without it raises :class:`lcw.errors.EngineError`.
"""

from lcw.engines.impact_law import HeldTorques, ImpactLaw, ImpactPhase, TorsoServo
from lcw.engines.mujoco_contacts import ContactRecord, FootContacts, TouchdownDetector
from lcw.engines.mujoco_engine import MujocoEngine, simulate_mujoco
from lcw.engines.mujoco_model import INTEGRATORS, MujocoSettings, MujocoWalker, SwingClearance, cross_check
from lcw.engines.mujoco_pushes import PUSH_WINDOW, PushForces
from lcw.sim.engine import Engine

__all__ = [
    "INTEGRATORS",
    "PUSH_WINDOW",
    "Engine",
    "FootContacts",
    "ContactRecord",
    "HeldTorques",
    "ImpactLaw",
    "ImpactPhase",
    "MujocoEngine",
    "MujocoSettings",
    "MujocoWalker",
    "PushForces",
    "SwingClearance",
    "TorsoServo",
    "TouchdownDetector",
    "cross_check",
    "simulate_mujoco",
]
