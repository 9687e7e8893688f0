"""Controllers by name for a sweep's cases, built once per process.

A case of a sweep (:mod:`lcw.sweeps.cases`) holds no walker and no controller, only a :class:`ControllerRef`
(a name of the registry or the text of a settings file, its N_c and its ``--set`` overrides): a worker
process builds the controller it names once, on its own walker (:func:`shared_walker`), and keeps it for
every later case (:func:`clear_caches` empties the caches, :func:`cache_size` counts them). In a case's table
row the reference is its :meth:`ControllerRef.columns`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace
from typing import Any

from lcw.analysis.section import from_section
from lcw.controllers.registry import CONTROLLERS, controller, settings_controller
from lcw.controllers.settings_files import SettingsFile, ablations, load_settings
from lcw.controllers.spec import ControllerSpec
from lcw.errors import ControllerError
from lcw.gait import GaitParameters
from lcw.model.walker import Walker, load_walker
from lcw.sim import simulate


@functools.cache
def shared_walker() -> Walker:
    """The packaged walker, once per process."""
    return load_walker()


@dataclass(frozen=True)
class ControllerRef:
    """A controller by name (:func:`lcw.controllers.registry.controller`) or by its settings file's text.

    Attributes:
        name: one of :data:`lcw.controllers.registry.CONTROLLERS`, or the settings file's name.
        decisions: N_c of an RHC (None: its settings').
        overrides: ``"path=value"`` changes of its settings, in order.
        source: the TOML text of its settings file (None: a name of the registry).
    """

    name: str
    decisions: int | None = None
    overrides: tuple[str, ...] = ()
    source: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "overrides", tuple(str(o) for o in self.overrides))
        if not isinstance(self.name, str) or not self.name:
            raise ControllerError(f"a controller name is one of {', '.join(CONTROLLERS)}, got {self.name!r}")

    @classmethod
    def of(cls, spec: ControllerSpec) -> ControllerRef:
        """The reference that builds ``spec`` again by name. Raises :class:`lcw.errors.ControllerError` for a
        spec whose RHC walks a gait of its own (workers design the profile's default gait) or whose settings
        are not those of its name."""
        if spec.gait is not None and spec.gait.params != replace(GaitParameters(), limits=spec.limits):
            raise ControllerError(
                f"{spec.name} walks its own gait parameters {spec.gait.params}: "
                "a sweep builds its controllers again, on its settings' default gait"
            )
        ref = cls(spec.name, spec.decisions, spec.overrides, spec.source)
        if ref.spec().settings != spec.settings:
            raise ControllerError(
                f"{spec.name}'s settings are not those its name (or settings file), N_c and overrides give: "
                "a sweep builds its controllers again from them (write its settings to a file, "
                "lcw.controllers.write_settings, and name the file)"
            )
        return ref

    @classmethod
    def named(cls, name: str, decisions: int | None = None, overrides: tuple[str, ...] = ()) -> ControllerRef:
        """The reference of a name of the registry or of a shipped ablation
        (:func:`lcw.controllers.ablations`, whose settings file's text it carries). Raises
        :class:`lcw.errors.ControllerError` for another name."""
        if name in CONTROLLERS:
            return cls(name, decisions, overrides)
        if name in ablations():
            return cls(name, decisions, overrides, load_settings(name).text)
        raise ControllerError(
            f"unknown controller {name!r}; choose one of {', '.join(CONTROLLERS)} or an ablation: "
            f"{', '.join(ablations())}"
        )

    def make(self, walker: Walker, **options: Any) -> ControllerSpec:
        """The controller on ``walker``, built now (``options``: those of :func:`lcw.controllers.controller`
        besides N_c and the overrides, e.g. a speed command)."""
        options = {"decisions": self.decisions, "overrides": self.overrides, **options}
        if self.source is not None:
            return settings_controller(SettingsFile.parse(self.name, self.source), walker, **options)
        return controller(self.name, walker, **options)

    def spec(self) -> ControllerSpec:
        """The controller on :func:`shared_walker`, built once per process (raises what
        :func:`lcw.controllers.registry.controller` raises for a bad name or override)."""
        return _spec(self)

    def warm(self) -> ControllerSpec:
        """:meth:`spec`, and once per process a step of it from its orbit guess, so that the compiled
        kernels its runs use are loaded (from Numba's cache) before the first case's time starts."""
        return _warm(self)

    def columns(self) -> dict:
        """Its columns in a sweep's table (what :class:`lcw.sweeps.cases.CaseFields` writes for a field
        holding it): ``controller``, ``decisions``, ``overrides``."""
        return {"controller": self.name, "decisions": self.decisions, "overrides": list(self.overrides)}


@functools.lru_cache(maxsize=64)
def _spec(ref: ControllerRef) -> ControllerSpec:
    return ref.make(shared_walker())


@functools.lru_cache(maxsize=64)
def _warm(ref: ControllerRef) -> ControllerSpec:
    spec = _spec(ref)
    walker = shared_walker()
    q, dq = from_section(spec.z_guess)
    simulate(walker, spec.build(walker), q, dq, 1)
    return spec


def clear_caches() -> None:
    """Forget the per-process walker and controllers (the next case builds them again)."""
    _warm.cache_clear()
    _spec.cache_clear()
    shared_walker.cache_clear()


def cache_size() -> int:
    """The controllers built and kept in this process."""
    return _spec.cache_info().currsize
