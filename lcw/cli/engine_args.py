"""The MuJoCo engine's options of the scripts that walk on it (``walk.py --engine mujoco``, ``sim_to_sim.py``,
``disturb.py --suite --engine mujoco``): ``--control-rate HZ`` and ``--engine-set PATH=VALUE`` (repeatable),
which changes any field of :class:`lcw.engines.MujocoSettings` by its dotted path as ``--set`` does a
controller's settings (:func:`lcw.config.with_overrides`): ``--engine-set impact_law.saturation=scale``,
``--engine-set impact_law=hold``, ``--engine-set contact_timeconst=0.01``,
``--engine-set retraction.clearance=0.03``.
Both make one :class:`lcw.studies.suite_settings.SuiteEngine` (:func:`engine_of`); a bad path or value, or
either option without the MuJoCo engine, is an error naming the option and the path (exit status 2).
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence

from lcw.cli.arguments import number
from lcw.errors import EngineError
from lcw.studies.suite_settings import SuiteEngine

EXAMPLES = "impact_law.saturation=scale, impact_law=hold, contact_timeconst=0.01, retraction.clearance=0.03"


def add_engine_arguments(parser: argparse.ArgumentParser, when: str = "MuJoCo engine") -> None:
    """``--control-rate`` and ``--engine-set``; ``when`` opens their help (which runs they apply to)."""
    parser.add_argument(
        "--control-rate",
        type=number(float, 0.0, 1e5, low_open=True),
        metavar="HZ",
        help=f"{when}: control ticks per second (default 1000)",
    )
    parser.add_argument(
        "--engine-set",
        action="append",
        default=[],
        metavar="PATH=VALUE",
        help=f"{when}: change a field of its settings (lcw.engines.MujocoSettings) by dotted path, "
        f"repeatable, in order, e.g. {EXAMPLES}",
    )


def engine_of(name: str, source: argparse.Namespace, first: Sequence[str] = ()) -> SuiteEngine:
    """The engine ``name`` with the options of ``source`` (parsed, or recorded in a suite's JSON): its
    ``control_rate`` and ``engine_set`` after the overrides ``first`` (a script's own options said as
    overrides, e.g. ``sim_to_sim.py --impact``). Raises :class:`lcw.errors.EngineError` naming the option:
    ``--control-rate`` or ``--engine-set`` on another engine than MuJoCo, a rate or an override MuJoCo's
    settings refuse (with the override's path)."""
    rate = getattr(source, "control_rate", None)
    overrides = (*first, *(getattr(source, "engine_set", None) or ()))
    if name != "mujoco":
        add = "(add --engine mujoco)"
        if rate is not None:
            raise EngineError(f"--control-rate: only the MuJoCo engine has a control rate {add}")
        if overrides:
            raise EngineError(f"--engine-set {overrides[0]}: only the MuJoCo engine has these settings {add}")
    try:
        SuiteEngine(name, rate)
    except EngineError as exc:
        given = "" if rate is None else f" --control-rate {rate:g}"
        raise EngineError(f"--engine {name}{given}: {exc}") from None
    try:
        return SuiteEngine(name, rate, overrides)
    except EngineError as exc:
        raise EngineError(f"--engine-set: {exc}") from None


def engine_from_args(
    parser: argparse.ArgumentParser, args: argparse.Namespace, name: str, first: Sequence[str] = ()
) -> SuiteEngine:
    """:func:`engine_of`, a bad option a usage error of ``parser`` (exit status 2)."""
    try:
        return engine_of(name, args, first)
    except EngineError as exc:
        parser.error(str(exc))
