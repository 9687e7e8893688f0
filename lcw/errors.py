"""Exceptions raised by lcw, each with a message that names the problem and its units."""

from __future__ import annotations


class LcwError(Exception):
    """Base class of all lcw errors."""


class ModelError(LcwError):
    """The walker description (URDF or parameters) is not the three-link walker lcw expects."""


class GaitError(LcwError):
    """Gait parameters for which no periodic orbit exists in the reference family."""


class ControllerError(LcwError):
    """The controller was configured with impossible settings."""


class StepMapError(LcwError):
    """A step of the Poincaré map did not end in a physical impact (fell, slipped, ...)."""


class EngineError(LcwError):
    """A simulation engine other than lcw's own is not installed, or was given impossible settings."""
