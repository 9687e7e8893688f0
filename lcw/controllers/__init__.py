"""Every controller lcw can run, by name: the registry (:func:`controller`, :data:`CONTROLLERS`,
:class:`ControllerSpec`), the named RHC profiles (:data:`PROFILES`), changes of a controller's settings by
dotted path (:func:`with_overrides`, the scripts' ``--set``), and the controllers a sweep's cases name
(:class:`ControllerRef`), built once per process (:func:`shared_walker`, :func:`clear_caches`,
:func:`cache_size`)."""

from lcw.controllers.cache import ControllerRef, cache_size, clear_caches, shared_walker
from lcw.controllers.overrides import with_overrides
from lcw.controllers.profiles import PROFILES, Profile, profile
from lcw.controllers.registry import CONTROLLERS, DEFAULT_CONTROLLER, ControllerSpec, controller

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CONTROLLER",
    "PROFILES",
    "ControllerRef",
    "ControllerSpec",
    "Profile",
    "cache_size",
    "clear_caches",
    "controller",
    "profile",
    "shared_walker",
    "with_overrides",
]
