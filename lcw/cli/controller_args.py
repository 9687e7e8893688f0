"""The controller options of the scripts: ``--controller NAME`` (a name of the registry,
:mod:`lcw.controllers`), ``--decisions N_c`` and ``--set PATH=VALUE``, made into a controller or a reference
to one; a bad combination is a usage error (exit status 2)."""

from __future__ import annotations

import argparse

from lcw.cli.arguments import number
from lcw.controllers import CONTROLLERS, DEFAULT_CONTROLLER, ControllerRef, ControllerSpec, controller
from lcw.errors import LcwError
from lcw.model.walker import Walker


def add_controller_arguments(
    parser: argparse.ArgumentParser, default: str | tuple[str, ...] | None = None, multiple: bool = False
) -> None:
    """``--controller NAME`` (one of :data:`lcw.controllers.CONTROLLERS`, default ``default`` or
    :data:`lcw.controllers.DEFAULT_CONTROLLER`; ``multiple``: one or more), ``--decisions N_c`` (RHC)
    and ``--set PATH=VALUE`` (repeatable changes of the controller's settings,
    :func:`lcw.controllers.with_overrides`)."""
    if default is None:
        default = (DEFAULT_CONTROLLER,) if multiple else DEFAULT_CONTROLLER

    parser.add_argument(
        "--controller",
        choices=CONTROLLERS,
        nargs="+" if multiple else None,
        default=list(default) if multiple else default,
        metavar="NAME",
        help=f"controller{'s' if multiple else ''}: {', '.join(CONTROLLERS)} (default "
        f"{' '.join(default) if multiple else default})",
    )
    parser.add_argument("--decisions", type=number(int, 1, 1000), help="RHC: decision instants per step N_c")
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help="change a setting of the controller, e.g. --set disturbance.rate=inf, --set tracking.frequency=20, "
        "--set alpha=0.8 (HZD); repeatable",
    )


def controller_spec(
    parser: argparse.ArgumentParser,
    args: argparse.Namespace,
    walker: Walker,
    name: str | None = None,
    **kwargs: object,
) -> ControllerSpec:
    """The :class:`lcw.controllers.ControllerSpec` of the parsed ``--controller`` (or ``name``),
    ``--decisions`` and ``--set``; a bad combination is a usage error (exit 2) that names it."""
    try:
        return controller(
            name or args.controller, walker, decisions=args.decisions, overrides=args.overrides, **kwargs
        )
    except LcwError as exc:
        parser.error(str(exc))


def controller_ref(
    parser: argparse.ArgumentParser, args: argparse.Namespace, name: str | None = None
) -> ControllerRef:
    """The :class:`lcw.controllers.ControllerRef` of the parsed ``--controller`` (or ``name``),
    ``--decisions`` and ``--set``, checked by building it once (its spec is then kept for the sweep's cases in
    this process); a bad combination is a usage error (exit 2)."""
    try:
        ref = ControllerRef(name or args.controller, args.decisions, tuple(args.overrides))
        ref.spec()
    except LcwError as exc:
        parser.error(str(exc))
    return ref
