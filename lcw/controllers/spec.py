"""A controller lcw can run, by name: what builds it, and its periodic orbit (:class:`ControllerSpec`).

A spec builds a fresh controller on a *model* walker (``spec.build(model)``; the model may differ from the
simulated plant, e.g. a wrong torso mass), knows a guess of its periodic orbit on the post-impact section
(``spec.z_guess``) and finds that orbit (:meth:`ControllerSpec.orbit`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from lcw.analysis.poincare import NewtonOptions, PeriodicOrbit, StepMap, find_fixed_point
from lcw.baselines.hzd import HZDGains
from lcw.gait import Gait, GaitFamily
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.walker import Walker
from lcw.rhc import RHCSettings, SpeedRamp, SpeedSchedule
from lcw.sim import Controller, SimulationOptions

if TYPE_CHECKING:
    from typing_extensions import Unpack


@dataclass
class ControllerSpec:
    """A controller by name (module doc).

    Attributes:
        name, label: its registry name and a label for tables.
        build: ``model walker -> fresh controller``.
        z_guess: a guess of its orbit's post-impact section state (the RHC's: its designed gait's).
        settings: its settings (:class:`lcw.rhc.RHCSettings` or :class:`lcw.baselines.hzd.HZDGains`).
        limits: the torque bound and friction its runs are judged against.
        gait: the gait the RHC walks on the spec's own walker (None for the HZD); with a speed command, the
            orbit of the first commanded speed, which the walk starts on.
        decisions, overrides: the N_c and the ``"path=value"`` changes it was built with (so that a sweep's
            workers can build it again, :class:`lcw.controllers.ControllerRef`).
        speed: the speed command (None: the designed gait, no command).
        family: the gait family a speed command walks (None without one).
        ramp: how the speed aimed at follows the command (None without one).
        source: the text of the settings file it was built from (:class:`lcw.controllers.SettingsFile`;
            None: a name of the registry).
    """

    name: str
    label: str
    build: Callable[[Walker], Controller]
    z_guess: np.ndarray
    settings: RHCSettings | HZDGains
    limits: PhysicalLimits = LIMITS
    gait: Gait | None = None
    decisions: int | None = None
    overrides: tuple[str, ...] = ()
    speed: SpeedSchedule | None = None
    family: GaitFamily | None = None
    ramp: SpeedRamp | None = None
    source: str | None = None
    _orbits: dict = field(default_factory=dict, repr=False)

    def factory(self, model: Walker) -> Callable[[], Controller]:
        """A callable returning a fresh controller on ``model`` (for :mod:`lcw.analysis`)."""
        return lambda: self.build(model)

    def orbit(
        self,
        plant: Walker,
        model: Walker | None = None,
        options: SimulationOptions | None = None,
        **newton: Unpack[NewtonOptions],
    ) -> PeriodicOrbit:
        """Its periodic orbit on ``plant`` with the controller on ``model`` (default: the plant), by Newton
        from :attr:`z_guess` (:func:`lcw.analysis.poincare.find_fixed_point`; ``newton``: its keyword
        options). Remembered for the default model and options."""
        key = (id(plant), id(model), tuple(sorted(newton.items()))) if options is None else None
        if key is not None and key in self._orbits:
            return self._orbits[key][1]
        step_map = StepMap(plant, self.factory(model or plant), options)
        orbit = find_fixed_point(step_map, self.z_guess, **newton)
        if key is not None:
            self._orbits[key] = (
                (plant, model),
                orbit,
            )  # keep the walkers alive so that their ids stay theirs
        return orbit
