"""The hybrid walker in simulation: the controller protocol, the hybrid parts (continuous dynamics, guard,
reset map), the two integrators and the simulator with its physical checks and records."""

from lcw.sim.blocks import BlockGuard
from lcw.sim.controller import (
    CheckingController,
    CheckInstants,
    CompiledLaw,
    Controller,
    FunctionController,
    LawController,
    passive,
)
from lcw.sim.engine import Engine
from lcw.sim.hybrid import DEFAULT_GUARD, FootContact, Guard, StanceAngle, guard, is_impact, swing_foot_height
from lcw.sim.options import INTEGRATORS, JUMP_POINTS, SimulationOptions, VelocityJump
from lcw.sim.records import JumpRecord, SimulationResult, StepRecord, Trajectory
from lcw.sim.simulator import simulate

__all__ = [
    "Engine",
    "DEFAULT_GUARD",
    "INTEGRATORS",
    "JUMP_POINTS",
    "BlockGuard",
    "CheckInstants",
    "CheckingController",
    "CompiledLaw",
    "Controller",
    "FootContact",
    "FunctionController",
    "Guard",
    "JumpRecord",
    "LawController",
    "SimulationOptions",
    "SimulationResult",
    "StanceAngle",
    "StepRecord",
    "Trajectory",
    "VelocityJump",
    "guard",
    "is_impact",
    "passive",
    "simulate",
    "swing_foot_height",
]
