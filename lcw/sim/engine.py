"""What a walk asks of a simulation engine other than lcw's own simulator (:func:`lcw.sim.simulate`): the
:class:`Engine` protocol, which :class:`lcw.engines.MujocoEngine` implements and :func:`lcw.walks.run_walk`
and the disturbance runs of :mod:`lcw.analysis.recovery` take."""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol

from numpy.typing import ArrayLike

from lcw.model.walker import Walker
from lcw.sim.controller import Controller
from lcw.sim.options import SimulationOptions
from lcw.sim.records import SimulationResult, StepRecord


class Engine(Protocol):
    """A simulation engine: walks a controller as :func:`lcw.sim.simulate` does, on its own physics."""

    name: str

    def simulate(
        self,
        walker: Walker,
        controller: Controller,
        q0: ArrayLike,
        dq0: ArrayLike,
        steps: int,
        options: SimulationOptions | None,
        on_step: Callable[[StepRecord], bool | None] | None,
        step_angle: float,
        model: Walker | None = None,
    ) -> SimulationResult:
        """Walk ``steps`` steps of ``walker`` under ``controller`` from (q0, dq0), like
        :func:`lcw.sim.simulate`; ``step_angle`` (rad) is the stance angle at the touchdowns of the orbit the
        controller walks (:attr:`lcw.walks.orbit.Orbit.step_angle`: where a swing clearance ends for a law
        without a planned step end), ``model`` the controller's rigid model (default ``walker``)."""
