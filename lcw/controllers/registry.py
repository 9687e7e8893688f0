"""The controller registry: the controllers lcw offers by name, each built by one function.

- ``hzd``: the HZD controller of Grizzle, Abba & Plestan (2001), the baseline (:mod:`lcw.baselines.hzd`);
- ``rhc``: the paper's receding-horizon controller (:meth:`lcw.rhc.RHCSettings.paper`);
- ``default``: the RHC lcw recommends (:meth:`lcw.rhc.RHCSettings.recommended`), the scripts' default.

:data:`CONTROLLERS` maps each name to its builder, :func:`controller` looks a name up; any other RHC is built
from its settings (:func:`rhc_controller`), e.g. those of a settings file (:func:`settings_controller`,
:mod:`lcw.controllers.settings_files`: the ablations lcw ships are such files). Every script takes
``--controller NAME`` or ``--settings FILE``. The RHC walks the gait designed on its model
(:func:`lcw.gait.design_gait`, once per model walker); the HZD walks its own orbit.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable, Iterable
from dataclasses import replace
from typing import Any, Protocol, TypedDict

from lcw.analysis.section import to_section
from lcw.baselines.hzd import HZDController, HZDGains, initial_guess
from lcw.config import with_overrides
from lcw.controllers.settings_files import SettingsFile
from lcw.controllers.spec import ControllerSpec
from lcw.errors import ControllerError
from lcw.gait import FamilySettings, Gait, GaitFamily, GaitParameters, design_gait, gait_family, verified
from lcw.model.walker import Walker
from lcw.rhc import RHCController, RHCSettings, SpeedCommandedRHC, SpeedRamp, SpeedSchedule
from lcw.sim import Controller


class Builder(Protocol):
    """What builds a controller of the registry: ``builder(walker, **options) -> ControllerSpec`` with the
    keyword options of :func:`controller`."""

    def __call__(self, walker: Walker, **options: Any) -> ControllerSpec: ...


class GaitOptions(TypedDict, total=False):
    """The keyword options of :func:`controller` on the gait an RHC walks: ``gait_params``, ``gait``,
    ``speed``, ``family``, ``ramp``."""

    gait_params: GaitParameters | None
    gait: Gait | None
    speed: SpeedSchedule | None
    family: GaitFamily | None
    ramp: SpeedRamp | None


class _Common(TypedDict):
    """The fields of an RHC's :class:`lcw.controllers.ControllerSpec` that say how it was built."""

    decisions: int | None
    overrides: tuple[str, ...]
    source: str | None


def hzd_controller(
    walker: Walker,
    *,
    decisions: int | None = None,
    overrides: Iterable[str] = (),
    gait_params: GaitParameters | None = None,
    gait: Gait | None = None,
    speed: SpeedSchedule | None = None,
    **_: Any,
) -> ControllerSpec:
    """The HZD baseline on ``walker`` with its gains changed by ``overrides`` (``"alpha=0.8"``)."""
    if speed is not None:
        raise ControllerError("the HZD controller walks its own orbit: a speed command is for the RHC")
    if decisions is not None:
        raise ControllerError("the HZD controller has no decision instants (--decisions is for the RHC)")
    if gait_params is not None or gait is not None:
        raise ControllerError("the HZD controller walks its own orbit: gait parameters are for the RHC")
    overrides = tuple(overrides)
    gains = with_overrides(HZDGains(), overrides)
    q, dq = initial_guess(walker, gains)
    build = lambda w: HZDController(w, gains)  # noqa: E731
    label = "HZD (Grizzle et al. 2001)"
    return ControllerSpec("hzd", label, build, to_section(q, dq), gains, overrides=overrides)


def rhc_settings(
    settings: RHCSettings, decisions: int | None = None, overrides: Iterable[str] = ()
) -> RHCSettings:
    """``settings`` with N_c = ``decisions`` (None: theirs) and the ``"path=value"`` ``overrides``."""
    settings = settings if decisions is None else replace(settings, decisions=decisions)
    return with_overrides(settings, tuple(overrides))


def rhc_controller(
    settings: RHCSettings,
    walker: Walker,
    *,
    name: str = "rhc",
    label: str = "RHC",
    source: str | None = None,
    decisions: int | None = None,
    overrides: Iterable[str] = (),
    gait_params: GaitParameters | None = None,
    gait: Gait | None = None,
    speed: SpeedSchedule | None = None,
    family: GaitFamily | None = None,
    ramp: SpeedRamp | None = None,
) -> ControllerSpec:
    """The RHC of ``settings`` on ``walker``, named ``name`` (``source``: the settings file's text, so that a
    sweep's workers build it again), with N_c = ``decisions`` (None: the settings') and ``overrides``; the
    other options are those of :func:`controller`."""
    overrides = tuple(overrides)
    settings = rhc_settings(settings, decisions, overrides)
    label = f"{label} (N_c = {settings.decisions})"
    common: _Common = {"decisions": decisions, "overrides": overrides, "source": source}
    if speed is not None:
        if gait_params is not None or gait is not None:
            raise ControllerError(
                "a speed command walks the orbits of the gait family: no gait parameters with it"
            )
        return _commanded(name, label, walker, settings, speed, family, ramp or SpeedRamp(), common)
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

    z = to_section(gait.q_plus, gait.dq_plus)
    return ControllerSpec(name, label, build, z, settings, settings.limits, gait, **common)


def _commanded(
    name: str,
    label: str,
    walker: Walker,
    settings: RHCSettings,
    speed: SpeedSchedule,
    family: GaitFamily | None,
    ramp: SpeedRamp,
    common: _Common,
) -> ControllerSpec:
    """The RHC of ``settings`` walking the speed command on the gait family (:func:`rhc_controller`)."""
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
        name, label, build, z, settings, settings.limits, start, speed=speed, family=fam, ramp=ramp, **common
    )


def settings_controller(file: SettingsFile, walker: Walker, **options: Any) -> ControllerSpec:
    """The RHC of a settings file (:func:`lcw.controllers.load_settings`), named by the file."""
    return rhc_controller(
        file.settings, walker, name=file.name, label=file.label, source=file.text, **options
    )


RHC_SETTINGS: dict[str, tuple[Callable[[], RHCSettings], str]] = {
    "rhc": (RHCSettings.paper, "RHC (the paper's)"),
    "default": (RHCSettings.recommended, "RHC, recommended"),
}
"""The settings and the label of the RHCs of the registry, by name."""


def _paper(walker: Walker, **options: Any) -> ControllerSpec:
    make, label = RHC_SETTINGS["rhc"]
    return rhc_controller(make(), walker, name="rhc", label=label, **options)


def _recommended(walker: Walker, **options: Any) -> ControllerSpec:
    make, label = RHC_SETTINGS["default"]
    return rhc_controller(make(), walker, name="default", label=label, **options)


CONTROLLERS: dict[str, Builder] = {"hzd": hzd_controller, "rhc": _paper, "default": _recommended}
"""The controllers lcw offers, by name: ``hzd`` (the baseline), ``rhc`` (the paper's), ``default`` (the
recommended RHC)."""

DEFAULT_CONTROLLER = "default"
"""The controller the scripts run when none is named."""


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
        decisions: N_c of an RHC (None: its settings'; the HZD has none and rejects it).
        overrides: ``"path=value"`` changes of its settings (:func:`lcw.config.with_overrides`), e.g.
            ``"rescue.frequency=20"`` for an RHC, ``"torque_limit=150"`` for the HZD.
        gait_params: the RHC's gait (default :class:`lcw.gait.GaitParameters` with the settings' limits).
        gait: an RHC gait already designed on ``walker`` (then ``gait_params`` is not used for it).
        speed: a speed command for the RHC (:class:`lcw.rhc.SpeedSchedule`): it starts on the orbit of the
            first speed of ``family`` and walks the family's orbits (:class:`lcw.rhc.SpeedCommandedRHC`).
        family: the gait family on ``walker`` (default: :func:`lcw.gait.gait_family` with the settings'
            limits, from the cache or built once).
        ramp: how the speed aimed at follows the command (default :class:`lcw.rhc.SpeedRamp`).

    Raises :class:`lcw.errors.ControllerError` for an unknown name, a bad override or option, and
    :class:`lcw.errors.GaitError` for a gait without a periodic orbit or a speed outside the family.
    """
    builder = CONTROLLERS.get(name)
    if builder is None:
        raise ControllerError(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)} (or an RHC settings file, "
            "--settings FILE)"
        )
    options = dict(gait_params=gait_params, gait=gait, speed=speed, family=family, ramp=ramp)
    return builder(walker, decisions=decisions, overrides=overrides, **options)
