"""The hybrid walker in simulation: the controller protocol, the hybrid parts (continuous dynamics, guard,
reset map), the two integrators and the simulator with its physical checks and records."""

from lcw.sim.controller import CompiledLaw, Controller, FunctionController, LawController, passive
from lcw.sim.hybrid import guard, is_impact
from lcw.sim.options import INTEGRATORS, SimulationOptions, VelocityJump
from lcw.sim.records import SimulationResult, StepRecord, Trajectory
from lcw.sim.simulator import simulate

__all__ = [
    "INTEGRATORS",
    "CompiledLaw",
    "Controller",
    "FunctionController",
    "LawController",
    "SimulationOptions",
    "SimulationResult",
    "StepRecord",
    "Trajectory",
    "VelocityJump",
    "guard",
    "is_impact",
    "passive",
    "simulate",
]
