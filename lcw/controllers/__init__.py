"""The controllers lcw can run: the registry (:func:`controller`, :data:`CONTROLLERS`: ``hzd``, ``rhc``,
``default``; :class:`ControllerSpec`), RHC settings files and the shipped ablations (:func:`load_settings`,
:func:`settings_controller`, :func:`ablations`), and the controllers a sweep's cases name
(:class:`ControllerRef`), built once per process (:func:`shared_walker`, :func:`clear_caches`,
:func:`cache_size`)."""

from lcw.config import with_overrides
from lcw.controllers.cache import ControllerRef, cache_size, clear_caches, shared_walker
from lcw.controllers.registry import (
    CONTROLLERS,
    DEFAULT_CONTROLLER,
    RHC_SETTINGS,
    controller,
    hzd_controller,
    rhc_controller,
    rhc_settings,
    settings_controller,
)
from lcw.controllers.settings_files import SettingsFile, ablations, load_settings, write_settings
from lcw.controllers.spec import ControllerSpec

__all__ = [
    "CONTROLLERS",
    "DEFAULT_CONTROLLER",
    "RHC_SETTINGS",
    "ControllerRef",
    "ControllerSpec",
    "SettingsFile",
    "ablations",
    "cache_size",
    "clear_caches",
    "controller",
    "hzd_controller",
    "load_settings",
    "rhc_controller",
    "rhc_settings",
    "settings_controller",
    "shared_walker",
    "with_overrides",
    "write_settings",
]
