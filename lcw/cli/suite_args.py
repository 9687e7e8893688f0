"""The options of ``scripts/disturb.py`` besides the controller and sweep options: those of each
controller's disturbance suite (:mod:`lcw.studies.disturbance_suite`) and those of the comparison of the
goals (``--suite``, :mod:`lcw.studies.comparison`), and the settings of either from the parsed options (the
suite's engine, ``--engine``, ``--control-rate`` and ``--engine-set``, :func:`suite_engine`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from lcw.analysis.disturbances import PUSH_POINTS
from lcw.cli.arguments import number, positive_float, positive_int
from lcw.cli.engine_args import add_engine_arguments, engine_of
from lcw.errors import EngineError
from lcw.model.parameters import LIMITS
from lcw.sim import SimulationOptions
from lcw.studies import comparison, disturbance_suite
from lcw.studies.disturbance_suite import DIRECTIONS, SCENARIOS
from lcw.studies.suite_settings import ENGINES, KINDS, PUSH_SCANS, SuiteEngine

SUITE = comparison.SuiteSettings()


def add_suite_arguments(parser: argparse.ArgumentParser) -> None:
    """``--suite`` and the options of the runs: what is disturbed, how much, how the pushes are searched, the
    steps, the tolerance and the torque limit, the output (``--json``, ``--out``)."""
    parser.add_argument("--suite", action="store_true", help="the comparison suite (see above)")
    parser.add_argument("--rows", nargs="+", choices=KINDS, default=list(KINDS), help="--suite: the row sets")
    parser.add_argument(
        "--push-times",
        type=positive_float,
        nargs="+",
        default=list(SUITE.push_times),
        metavar="S",
        help="--suite: the push phases in the step (s, for a 0.8 s step; default 0.05 0.15 ... 0.75)",
    )
    parser.add_argument(
        "--push-scan",
        choices=PUSH_SCANS,
        default=SUITE.push_scan,
        help="--suite: scan every phase to its own first failure (envelope, the default), or every phase "
        "only up to the smallest first failure (minimum: the least figure exact, the others lower bounds)",
    )
    parser.add_argument(
        "--unlimited", action="store_true", help="--suite: also the push envelopes at any torque"
    )
    parser.add_argument(
        "--reduce",
        type=Path,
        metavar="JSON",
        help="--suite: reduce the cases of a suite's JSON (--json) again instead of running them",
    )
    parser.add_argument(
        "--engine",
        choices=ENGINES,
        help="--suite: the engine every walk runs on, lcw's rigid simulator (the default) or MuJoCo "
        '(pip install -e ".[mujoco]"), which applies the same disturbances its own way',
    )
    add_engine_arguments(parser, "--suite --engine mujoco")
    parser.add_argument("--scenario", choices=(*SCENARIOS, "all"), default="all")
    parser.add_argument("--json", type=Path, help="write all outcomes as JSON here")
    parser.add_argument(
        "--out", type=Path, default=Path("out"), help="directory of the figures (default out/)"
    )
    parser.add_argument("--steps", type=number(int, 2), help="steps per run (default 15, --suite 30)")
    parser.add_argument(
        "--tol", type=positive_float, default=1e-3, help="recovery tolerance on the section state"
    )
    parser.add_argument(
        "--torque-limit", type=positive_float, default=LIMITS.u_max, help="torque limit for the pushes (N m)"
    )
    parser.add_argument(
        "--resolution",
        type=positive_float,
        default=0.5,
        help="resolution of the pushes (N s): the bisection's, --suite the impulse grid's",
    )
    parser.add_argument(
        "--max-push", type=positive_float, help="largest push tried (N s; default 100, --suite 40)"
    )
    parser.add_argument("--points", nargs="+", choices=PUSH_POINTS, default=list(PUSH_POINTS))
    parser.add_argument("--directions", nargs="+", choices=DIRECTIONS, default=list(DIRECTIONS))
    parser.add_argument("--no-limited", action="store_true", help="skip the searches with the torque limit")
    parser.add_argument(
        "--push-start", type=positive_float, default=2.0, help="first push tried (N s, then doubled)"
    )
    parser.add_argument("--push-step", type=number(int, 0), default=0, help="step of the push (default 0)")
    parser.add_argument(
        "--push-time", type=positive_float, help="time of the push in its step (s, default mid-step)"
    )
    parser.add_argument(
        "--example-push", type=number(float, 0.0), default=5.0, help="push of the example figure (N s)"
    )
    parser.add_argument(
        "--mass-error",
        type=number(float, 0.0, 0.9),
        default=0.2,
        help="relative torso-mass error of the model",
    )
    parser.add_argument(
        "--slope-deg", type=number(float, 0.0, 44.0), nargs="+", default=[2.0], help="ground slopes (deg)"
    )
    parser.add_argument(
        "--noise", type=number(float, 0.0), nargs=2, default=(1e-3, 1e-2), metavar=("SIGMA_Q", "SIGMA_DQ")
    )
    parser.add_argument(
        "--noise-seeds", type=positive_int, help="noise: runs per level, seeds 0..N-1 (default 1, --suite 5)"
    )
    parser.add_argument(
        "--integrator", choices=("auto", "scipy", "compiled"), help="simulator integrator (default auto)"
    )


def suite_settings(args: argparse.Namespace) -> disturbance_suite.SuiteSettings:
    """The :class:`lcw.studies.disturbance_suite.SuiteSettings` of the parsed options (``args.steps`` and
    ``args.noise_seeds`` given)."""
    return disturbance_suite.SuiteSettings(
        steps=args.steps,
        tol=args.tol,
        torque_limit=args.torque_limit,
        resolution=args.resolution,
        max_push=100.0 if args.max_push is None else args.max_push,
        push_start=args.push_start,
        points=tuple(args.points),
        directions=tuple(args.directions),
        limited=not args.no_limited,
        push_step=args.push_step,
        push_time=args.push_time,
        mass_error=args.mass_error,
        slope_deg=tuple(args.slope_deg),
        noise=tuple(args.noise),
        noise_seeds=args.noise_seeds,
        simulation=None if args.integrator is None else SimulationOptions(integrator=args.integrator),
    )


def comparison_settings(source: argparse.Namespace) -> comparison.SuiteSettings:
    """The :class:`lcw.studies.comparison.SuiteSettings` of the parsed options (or of those a suite's JSON
    recorded, ``--reduce``). Raises :class:`lcw.errors.LcwError` for settings out of their ranges."""
    return comparison.SuiteSettings(
        kinds=tuple(source.rows),
        steps=source.steps or 30,
        tol=source.tol,
        torque_limit=source.torque_limit,
        push_points=tuple(source.points),
        push_directions=tuple(source.directions),
        push_times=tuple(source.push_times),
        resolution=source.resolution,
        max_push=SUITE.max_push if source.max_push is None else source.max_push,
        push_scan=getattr(source, "push_scan", SUITE.push_scan),
        unlimited=source.unlimited,
        seeds=source.noise_seeds or 5,
        simulation=None if source.integrator is None else SimulationOptions(integrator=source.integrator),
    )


def suite_engine(source: argparse.Namespace, check: bool = True) -> SuiteEngine:
    """The :class:`lcw.studies.suite_settings.SuiteEngine` of the parsed options (or of those a suite's JSON
    recorded, ``--reduce``; one without them ran on lcw's engine), checked before any case runs. Raises
    :class:`lcw.errors.EngineError` naming the option: ``--control-rate`` or ``--engine-set`` without
    ``--engine mujoco``, ``--integrator`` (lcw's simulator's) with it, a rate or an override MuJoCo refuses
    (:func:`lcw.cli.engine_args.engine_of`), or (with ``check``) MuJoCo not installed."""
    name = getattr(source, "engine", None) or "lcw"
    if name == "mujoco" and getattr(source, "integrator", None) is not None:
        raise EngineError(
            "--integrator: it chooses lcw's simulator's integrator; the MuJoCo engine integrates with "
            "MuJoCo's own (leave --integrator out, or use --engine lcw)"
        )
    engine = engine_of(name, source)
    if check:
        try:
            engine.check()
        except EngineError as exc:
            raise EngineError(f"--engine {name}: {exc}") from None
    return engine
