"""The controller options of the scripts: ``--controller NAME`` (a name of the registry,
:mod:`lcw.controllers`: ``hzd``, ``rhc``, ``default``) or ``--settings FILE`` (an RHC settings file, or the
name of a shipped ablation), ``--decisions N_c`` and ``--set PATH=VALUE``, made into a controller or a
reference to one; a bad combination is a usage error (exit status 2)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from lcw.cli.arguments import number
from lcw.controllers import (
    CONTROLLERS,
    DEFAULT_CONTROLLER,
    RHC_SETTINGS,
    ControllerRef,
    ControllerSpec,
    SettingsFile,
    ablations,
    controller,
    load_settings,
    rhc_settings,
    settings_controller,
    write_settings,
)
from lcw.errors import LcwError
from lcw.model.walker import Walker
from lcw.rhc import RHCSettings

if TYPE_CHECKING:
    from typing_extensions import Unpack

    from lcw.controllers.registry import GaitOptions


def add_controller_arguments(
    parser: argparse.ArgumentParser, default: str | tuple[str, ...] | None = None, multiple: bool = False
) -> None:
    """``--controller NAME`` (one of :data:`lcw.controllers.CONTROLLERS`, default ``default`` or
    :data:`lcw.controllers.DEFAULT_CONTROLLER`; ``multiple``: one or more), ``--settings FILE`` (an RHC
    settings file; ``multiple``: one or more, compared beside the named controllers), ``--decisions N_c``
    (RHC) and ``--set PATH=VALUE`` (repeatable changes of the controller's settings,
    :func:`lcw.config.with_overrides`). Call :func:`controller_names` after parsing."""
    if default is None:
        default = (DEFAULT_CONTROLLER,) if multiple else DEFAULT_CONTROLLER
    shown = " ".join(default) if multiple else default
    parser.set_defaults(controller_default=list(default) if multiple else default)
    parser.add_argument(
        "--controller",
        choices=tuple(CONTROLLERS),
        nargs="+" if multiple else None,
        default=None,
        metavar="NAME",
        help=f"controller{'s' if multiple else ''}: {', '.join(CONTROLLERS)} (default {shown}, without "
        "--settings)",
    )
    parser.add_argument(
        "--settings",
        nargs="+" if multiple else None,
        default=None,
        metavar="FILE",
        help=f"an RHC configured by a settings file (TOML), or one of lcw's ablations by name: "
        f"{', '.join(ablations())}{'; repeatable, beside --controller' if multiple else ''}",
    )
    parser.add_argument("--decisions", type=number(int, 1, 1000), help="RHC: decision instants per step N_c")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="change a setting of the controller, e.g. --set rescue.frequency=20, "
        "--set tracking.frequency=20, --set alpha=0.8 (HZD); repeatable",
    )


def controller_names(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """Resolve the parsed controller options: ``args.controller`` becomes the controller's name (with one
    controller) or the list of names (with several; a settings file's name is its stem), and
    ``args.settings_files`` the settings files read (a bad file is a usage error that names the key);
    ``args.controller_given``: whether the options named any controller."""
    many = isinstance(args.controller_default, list)
    given = [] if args.settings is None else (args.settings if many else [args.settings])
    try:
        args.settings_files = [load_settings(f) for f in given]
    except LcwError as exc:
        parser.error(f"--settings: {exc}")
    names = [f.name for f in args.settings_files]
    args.controller_given = args.controller is not None or bool(given)
    if many:
        named = args.controller if args.controller is not None else ([] if given else args.controller_default)
        args.controller = list(dict.fromkeys([*named, *names]))
    elif given:
        if args.controller not in (None, "rhc"):
            parser.error(f"--settings gives an RHC's settings: leave out --controller {args.controller}")
        args.controller = names[0]
    else:
        args.controller = args.controller or args.controller_default


def _file(args: argparse.Namespace, name: str) -> SettingsFile | None:
    return next((f for f in getattr(args, "settings_files", []) if f.name == name), None)


def controller_spec(
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
    walker: Walker,
    name: str | None = None,
    **kwargs: Unpack[GaitOptions],
) -> ControllerSpec:
    """The :class:`lcw.controllers.ControllerSpec` of the parsed ``--controller`` or ``--settings`` (or
    ``name``), ``--decisions`` and ``--set``; a bad combination is a usage error (exit 2) that names it."""
    if not hasattr(args, "settings_files"):
        controller_names(parser, args)
    name = name or args.controller
    decisions, overrides = args.decisions, args.overrides
    try:
        file = _file(args, name)
        if file is not None:
            return settings_controller(file, walker, decisions=decisions, overrides=overrides, **kwargs)
        return controller(name, walker, decisions=decisions, overrides=overrides, **kwargs)
    except LcwError as exc:
        parser.error(str(exc))


def controller_ref(
    parser: argparse.ArgumentParser, args: argparse.Namespace, name: str | None = None, check: bool = True
) -> ControllerRef:
    """The :class:`lcw.controllers.ControllerRef` of the parsed ``--controller`` or ``--settings`` (or
    ``name``: also a shipped ablation's), ``--decisions`` and ``--set``, checked by building it once
    (``check``; its spec is then kept for the sweep's cases in this process); a bad combination is a usage
    error (exit 2)."""
    if not hasattr(args, "settings_files"):
        controller_names(parser, args)
    name = name or args.controller
    file = _file(args, name)
    try:
        if file is None:
            ref = ControllerRef.named(name, args.decisions, tuple(args.overrides))
        else:
            ref = ControllerRef(name, args.decisions, tuple(args.overrides), file.text)
        if check:
            ref.spec()
    except LcwError as exc:
        parser.error(str(exc))
    return ref


def write_controller_settings(parser: argparse.ArgumentParser, args: argparse.Namespace, path: Path) -> Path:
    """Write the RHC settings of the parsed controller options (``--decisions`` and ``--set`` applied) to
    the TOML file ``path``, labelled as the controller (:func:`lcw.controllers.write_settings`); the HZD has
    none, a usage error."""
    if not hasattr(args, "settings_files"):
        controller_names(parser, args)
    file = _file(args, args.controller)
    if file is None and args.controller not in RHC_SETTINGS:
        parser.error(f"--write-settings: the {args.controller} controller has no RHC settings to write")
    base, label = (file.settings, file.label) if file is not None else _registry_settings(args.controller)
    try:
        return write_settings(rhc_settings(base, args.decisions, args.overrides), path, label)
    except LcwError as exc:
        parser.error(str(exc))
    except OSError as exc:
        parser.error(f"--write-settings: cannot write {path}: {exc.strerror or exc}")


def _registry_settings(name: str) -> tuple[RHCSettings, str]:
    make, label = RHC_SETTINGS[name]
    return make(), label
