"""The controller registry: every controller lcw can run, by name, with one builder signature.

:func:`controller` gives a :class:`ControllerSpec` for a name of :data:`CONTROLLERS`: the HZD baseline
(``hzd``, :mod:`lcw.baselines.hzd`) or an RHC profile (``rhc``, ``rhc2``, ``rhc-p``, ...,
:mod:`lcw.controllers.profiles`). Every script takes ``--controller NAME`` from here.

A spec builds a fresh controller on a *model* walker (``spec.build(model)``; the model may differ from the
simulated plant, e.g. a wrong torso mass), knows a guess of its periodic orbit on the post-impact section
(``spec.z_guess``) and finds that orbit (:meth:`ControllerSpec.orbit`). The RHC walks the gait designed on
its model (:func:`lcw.gait.design_gait`, once per model walker); the HZD walks its own orbit.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field, replace

import numpy as np

from lcw.analysis.poincare import PeriodicOrbit, StepMap, find_fixed_point
from lcw.analysis.section import to_section
from lcw.baselines.hzd import HZDController, HZDGains, initial_guess
from lcw.controllers.overrides import with_overrides
from lcw.controllers.profiles import PROFILES, profile
from lcw.errors import ControllerError
from lcw.gait import FamilySettings, Gait, GaitFamily, GaitParameters, design_gait, gait_family, verified
from lcw.model.parameters import LIMITS, PhysicalLimits
from lcw.model.walker import Walker
from lcw.rhc import RHCController, RHCSettings, SpeedCommandedRHC, SpeedRamp, SpeedSchedule
from lcw.sim import Controller, SimulationOptions

CONTROLLERS: tuple[str, ...] = ("hzd", *PROFILES)
"""Every controller name: the HZD baseline and the RHC profiles."""

DEFAULT_CONTROLLER = "rhc-mn"
"""The controller the scripts run when none is named: the model belief for disturbances (docs/model_belief.md)."""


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
            workers can build it again by name, :class:`lcw.controllers.ControllerRef`).
        speed: the speed command (None: the designed gait, no command).
        family: the gait family a speed command walks (None without one).
        ramp: how the speed aimed at follows the command (None without one).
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
    _orbits: dict = field(default_factory=dict, repr=False)

    def factory(self, model: Walker) -> Callable[[], Controller]:
        """A callable returning a fresh controller on ``model`` (for :mod:`lcw.analysis`)."""
        return lambda: self.build(model)

    def orbit(
        self,
        plant: Walker,
        model: Walker | None = None,
        options: SimulationOptions | None = None,
        **newton: float,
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


def controller(
    name: str,
    walker: Walker,
    *,
    decisions: int | None = None,
    overrides: Iterable[str] = (),
    gait_params: GaitParameters | None = None,
    gait: Gait | None = None,
    speed: SpeedSchedule | None = None,
    family: GaitFamily | None = None,
    ramp: SpeedRamp | None = None,
) -> ControllerSpec:
    """The controller ``name`` (one of :data:`CONTROLLERS`) on ``walker``.

    Args:
        decisions: N_c of an RHC (None: the profile's; the HZD has none and rejects it).
        overrides: ``"path=value"`` changes of its settings (:func:`lcw.controllers.with_overrides`),
            e.g. ``"disturbance.rate=inf"`` for an RHC, ``"torque_limit=150"`` for the HZD.
        gait_params: the RHC's gait (default :class:`lcw.gait.GaitParameters` with the profile's limits).
        gait: an RHC gait already designed on ``walker`` (then ``gait_params`` is not used for it).
        speed: a speed command for the RHC (:class:`lcw.rhc.SpeedSchedule`): it starts on the orbit of the
            first speed of ``family`` and walks the family's orbits (:class:`lcw.rhc.SpeedCommandedRHC`).
        family: the gait family on ``walker`` (default: :func:`lcw.gait.gait_family` with the profile's limits,
            from the cache or built once).
        ramp: how the speed aimed at follows the command (default :class:`lcw.rhc.SpeedRamp`).

    Raises :class:`lcw.errors.ControllerError` for an unknown name, a bad override or option, and
    :class:`lcw.errors.GaitError` for a gait without a periodic orbit or a speed outside the family.
    """
    overrides = tuple(overrides)
    if name == "hzd":
        if speed is not None:
            raise ControllerError("the HZD controller walks its own orbit: a speed command is for the RHC")
        if decisions is not None:
            raise ControllerError("the HZD controller has no decision instants (--decisions is for the RHC)")
        if gait_params is not None or gait is not None:
            raise ControllerError("the HZD controller walks its own orbit: gait parameters are for the RHC")
        gains = with_overrides(HZDGains(), overrides)
        q, dq = initial_guess(walker, gains)
        return ControllerSpec(
            "hzd",
            "HZD (Grizzle et al. 2001)",
            lambda w: HZDController(w, gains),
            to_section(q, dq),
            gains,
            overrides=overrides,
        )
    if name not in PROFILES:
        raise ControllerError(f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)}")
    settings, label = profile(name, decisions, overrides)
    if speed is not None:
        if gait_params is not None or gait is not None:
            raise ControllerError(
                "a speed command walks the orbits of the gait family: no gait parameters with it"
            )
        return _commanded(
            name, label, walker, settings, speed, family, ramp or SpeedRamp(), decisions, overrides
        )
    params = replace(gait_params or GaitParameters(), limits=settings.limits)
    if gait is None:
        gait = design_gait(walker, params)
    gaits: dict[int, tuple[weakref.ref, Gait]] = {id(walker): (weakref.ref(walker), gait)}

    def build(model: Walker) -> Controller:
        hit = gaits.get(id(model))
        if hit is None or hit[0]() is not model:
            hit = (weakref.ref(model), design_gait(model, params))  # the gait designed on the model, once
            gaits[id(model)] = hit
        return RHCController(model, hit[1], settings)

    return ControllerSpec(
        name,
        label,
        build,
        to_section(gait.q_plus, gait.dq_plus),
        settings,
        settings.limits,
        gait,
        decisions,
        overrides,
    )


def _commanded(
    name: str,
    label: str,
    walker: Walker,
    settings: RHCSettings,
    speed: SpeedSchedule,
    family: GaitFamily | None,
    ramp: SpeedRamp,
    decisions: int | None,
    overrides: tuple[str, ...],
) -> ControllerSpec:
    """The RHC of ``settings`` walking the speed command on the gait family (:func:`controller`)."""
    fam_settings = FamilySettings(limits=settings.limits)
    fam = family or gait_family(walker, fam_settings)
    for v in speed.speeds:
        fam.check_speed(v)
    start = verified(walker, fam.gait(speed.speeds[0], walker))
    families: dict[int, tuple[weakref.ref, GaitFamily]] = {id(walker): (weakref.ref(walker), fam)}

    def build(model: Walker) -> Controller:
        hit = families.get(id(model))
        if hit is None or hit[0]() is not model:
            hit = (weakref.ref(model), gait_family(model, fam_settings))  # the family of the model, once
            families[id(model)] = hit
        on_model = hit[1]
        gait = start if model is walker else on_model.gait(speed.speeds[0], model)
        rhc = RHCController(model, gait, settings)
        return SpeedCommandedRHC(rhc, speed, lambda v: on_model.gait(v, model), ramp)

    label = f"{label}, speed command {speed.text()} m/s"
    z = to_section(start.q_plus, start.dq_plus)
    return ControllerSpec(
        name,
        label,
        build,
        z,
        settings,
        settings.limits,
        start,
        decisions,
        overrides,
        speed=speed,
        family=fam,
        ramp=ramp,
    )
