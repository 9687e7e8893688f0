"""RHC settings files: a controller configured in TOML (:mod:`lcw.config.codec`), and the ablations lcw
ships as such files.

A settings file holds an :class:`lcw.rhc.RHCSettings`: the fields that differ from the paper's RHC, each
part a table (``[state]``, ``[[supervisors]]``, ...). Its first comment line is the controller's label.
``python scripts/walk.py --settings FILE`` walks it; :func:`write_settings` writes any settings to a file.
The ablations (:func:`ablations`: the steps from the paper's RHC to the recommended one, each measured
against disturbances) are files of the package, found by their name (``--settings rhc-p``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from lcw.config import codec
from lcw.errors import ConfigError
from lcw.rhc import RHCSettings

ABLATIONS = Path(__file__).resolve().parent / "ablations"
"""The folder of the shipped ablations' settings files."""


@dataclass(frozen=True)
class SettingsFile:
    """An RHC's settings read from TOML.

    Attributes:
        name: the controller's name: the file's stem.
        label: its label for tables: the file's first comment line (else "settings NAME").
        text: the file's text (what a sweep's workers rebuild it from).
        settings: the settings.
    """

    name: str
    label: str
    text: str
    settings: RHCSettings

    @classmethod
    def parse(cls, name: str, text: str) -> SettingsFile:
        """The settings file ``name`` of TOML ``text``; raises :class:`lcw.errors.ConfigError` naming the file
        and the key for a bad one."""
        settings = codec.from_data(RHCSettings, codec.loads(text, f"{name}.toml"), f"{name}.toml")
        first = next((line for line in text.splitlines() if line.strip()), "")
        label = first.lstrip("#").strip() if first.startswith("#") else f"settings {name}"
        return cls(name, label or f"settings {name}", text, settings)


def load_settings(source: str | Path) -> SettingsFile:
    """The settings file at the path ``source``, or the shipped ablation of that name (:func:`ablations`).
    Raises :class:`lcw.errors.ConfigError` for a missing or a bad file."""
    path = Path(source)
    if not path.is_file() and (ABLATIONS / f"{source}.toml").is_file():
        path = ABLATIONS / f"{source}.toml"
    if not path.is_file():
        raise ConfigError(
            f"no settings file {str(source)!r}: give the path of a TOML file, or one of lcw's ablations: "
            f"{', '.join(ablations())}"
        )
    try:
        text = path.read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read the settings file {path}: {exc.strerror or exc}") from None
    return SettingsFile.parse(path.stem, text)


def ablations() -> list[str]:
    """The names of the shipped ablations, in order."""
    return sorted(p.stem for p in ABLATIONS.glob("*.toml"))


def write_settings(settings: RHCSettings, path: str | Path, label: str = "") -> Path:
    """Write ``settings`` to the TOML file ``path``, with ``label`` as its first comment line."""
    return codec.write(settings, path, label)
