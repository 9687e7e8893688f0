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


class SweepError(LcwError):
    """A sweep cannot run as asked: a bad option, an unreachable scheduler, a table that cannot be read."""


class DisturbanceError(LcwError, ValueError):
    """A disturbance that cannot be applied (a push on an unknown point, a slope out of range, ...).

    Attributes:
        field: the field of :class:`lcw.analysis.disturbances.Disturbances` it is about ("pushes", "slope",
            "plant_torso_mass", "noise", "seed").
    """

    def __init__(self, message: str, field: str | None = None) -> None:
        super().__init__(message)
        self.field = field


class MetastabilityError(LcwError, ValueError):
    """Input to the metastability estimators (:mod:`lcw.analysis.metastability`, :mod:`lcw.analysis.mesh`)
    that describes no chain or no walks: a matrix that is not stochastic, negative step counts, a mesh
    without points, ... The message names the argument."""


class EngineError(LcwError):
    """A simulation engine other than lcw's own is not installed, or was given impossible settings."""


def check_fields(settings: object, checks: dict[str, bool]) -> None:
    """Raise :class:`ControllerError` naming the first field of ``settings`` whose range check in ``checks``
    (field name -> whether its value is in range) failed, with its value."""
    for name, ok in checks.items():
        if not ok:
            raise ControllerError(
                f"{type(settings).__name__}.{name} out of range: {getattr(settings, name)!r}"
            )


class ConfigError(LcwError, ValueError):
    """A settings file that cannot be read, or that does not describe the settings it is read as (the
    message names the file and the key)."""
