"""Controllers by name for a sweep's cases, built once per process.

A case of a sweep (:mod:`lcw.sweeps.cases`) holds no walker and no controller, only a :class:`ControllerRef`
(a name of the registry, its N_c and its ``--set`` overrides): a worker process builds the controller it
names once, on its own walker (:func:`shared_walker`), and keeps it for every later case
(:func:`clear_caches` empties the caches, :func:`cache_size` counts them). In a case's table row the
reference is its :meth:`ControllerRef.columns`.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

from lcw.analysis.section import from_section
from lcw.controllers.registry import CONTROLLERS, ControllerSpec, controller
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
    """A controller of the registry by name (:func:`lcw.controllers.registry.controller`).

    Attributes:
        name: one of :data:`lcw.controllers.registry.CONTROLLERS`.
        decisions: N_c of an RHC (None: the profile's).
        overrides: ``"path=value"`` changes of its settings, in order.
    """

    name: str
    decisions: int | None = None
    overrides: tuple[str, ...] = ()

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
                f"{spec.name} walks its own gait parameters {spec.gait.params}: a sweep builds its controllers "
                "by name, on the profile's default gait"
            )
        ref = cls(spec.name, spec.decisions, spec.overrides)
        if ref.spec().settings != spec.settings:
            raise ControllerError(
                f"{spec.name}'s settings are not those its name, N_c and overrides give: a sweep builds its "
                "controllers by name (add a profile to lcw.controllers.profiles.PROFILES for a new one)"
            )
        return ref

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
    return controller(ref.name, shared_walker(), decisions=ref.decisions, overrides=ref.overrides)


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
