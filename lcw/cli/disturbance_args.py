"""The disturbance options of the scripts: ``--push POINT:IMPULSE:STEP:TIME`` (repeatable),
``--slope-deg DEG``, ``--plant-torso-mass KG``, ``--noise SIGMA_Q SIGMA_DQ``, ``--random-push POINT:SIGMA``
and ``--seed N``, and the ground: ``--step-edge X:DH`` (repeatable), ``--rough-ground SIGMA``,
``--block-width W``, ``--ground-seed N`` (:mod:`lcw.model.ground`), made into one
:class:`lcw.analysis.disturbances.Disturbances`; a bad value is a usage error (exit status 2) naming the
option.
"""

from __future__ import annotations

import argparse
import math
from typing import NoReturn

from lcw.analysis.disturbances import (
    MAX_SLOPE_DEG,
    PUSH_POINTS,
    Disturbances,
    Push,
    RandomPushes,
    SensorNoise,
)
from lcw.errors import DisturbanceError
from lcw.model.ground import (
    BLOCK_WIDTH,
    BLOCK_WIDTH_RANGE,
    FLAT,
    MAX_ROUGHNESS,
    MAX_STEP,
    ROUGH_PER_STEP,
    ROUGH_START,
    Ground,
    rough_ground,
    step_edges,
)

OPTIONS = {
    "pushes": "--push",
    "slope": "--slope-deg",
    "plant_torso_mass": "--plant-torso-mass",
    "noise": "--noise",
    "random_pushes": "--random-push",
    "seed": "--seed",
    "ground": "--step-edge/--rough-ground",
    "step_edges": "--step-edge",
    "rough_ground": "--rough-ground",
    "block_width": "--block-width",
    "ground_seed": "--ground-seed",
}
"""The option of each field of :class:`lcw.analysis.disturbances.Disturbances` (and of the ground's
builders, :mod:`lcw.model.ground`)."""


def push_argument(text: str) -> Push:
    """An argparse ``type=``: ``POINT:IMPULSE:STEP:TIME`` -> :class:`lcw.analysis.disturbances.Push`."""
    parts = text.split(":")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"{text!r} is not POINT:IMPULSE:STEP:TIME (e.g. hip:5:1:0.4)")
    point, impulse, step, when = parts
    try:
        values = float(impulse), int(step), float(when)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r}: IMPULSE (N s) and TIME (s) must be numbers, STEP an integer"
        ) from None
    try:
        return Push(point, *values)
    except DisturbanceError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def random_push_argument(text: str) -> RandomPushes:
    """An argparse ``type=``: ``POINT:SIGMA`` -> :class:`lcw.analysis.disturbances.RandomPushes`."""
    parts = text.split(":")
    if len(parts) != 2:
        raise argparse.ArgumentTypeError(f"{text!r} is not POINT:SIGMA (e.g. hip:2)")
    point, sigma = parts
    try:
        value = float(sigma)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: SIGMA (N s) must be a number") from None
    try:
        return RandomPushes(value, point)
    except DisturbanceError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None


def step_edge_argument(text: str) -> tuple[float, float]:
    """An argparse ``type=``: ``X:DH`` (m, m) -> (X, DH), checked by :func:`lcw.model.ground.step_edges`."""
    parts = text.split(":")
    try:
        if len(parts) != 2:
            raise ValueError
        x, dh = float(parts[0]), float(parts[1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X:DH, two numbers in m (e.g. 1.8:-0.02)") from None
    try:
        step_edges([(x, dh)])
    except DisturbanceError as exc:
        raise argparse.ArgumentTypeError(f"{text!r}: {exc}") from None
    return x, dh


def _finite(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{text!r} must be finite")
    return value


_finite.__name__ = "float"


def add_disturbance_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of the module doc, in their own group of ``parser``'s help."""
    g = parser.add_argument_group("disturbances (unknown to the controller, which keeps its nominal model)")
    g.add_argument(
        "--push",
        dest="pushes",
        type=push_argument,
        action="append",
        default=[],
        metavar="POINT:IMPULSE:STEP:TIME",
        help=f"a horizontal push, repeatable: POINT {' or '.join(PUSH_POINTS)}, IMPULSE in N s (+ forward), "
        "STEP the step index from 0, TIME in s after that step's actual start, "
        "in (0, T] with T the nominal step duration of the controller's orbit (0.8 s for the default gait, "
        "0.828 s for hzd); a push whose step ends sooner does not act (the summary says so)",
    )
    g.add_argument(
        "--slope-deg",
        type=_finite,
        default=0.0,
        metavar="DEG",
        help=f"ground slope in deg, + downhill, within +-{MAX_SLOPE_DEG:g}",
    )
    g.add_argument(
        "--plant-torso-mass",
        type=_finite,
        default=None,
        metavar="KG",
        help="the simulated walker's torso mass in kg, > 0; none: the controller's model's",
    )
    g.add_argument(
        "--noise",
        type=_finite,
        nargs=2,
        default=None,
        metavar=("SIGMA_Q", "SIGMA_DQ"),
        help="Gaussian noise on the measured state, std in rad and rad/s, drawn every 5 ms and held",
    )
    g.add_argument(
        "--random-push",
        dest="random_pushes",
        type=random_push_argument,
        default=None,
        metavar="POINT:SIGMA",
        help=f"a push on every step: POINT {' or '.join(PUSH_POINTS)}, the impulse from N(0, SIGMA^2) N s "
        "(SIGMA > 0), at a uniformly random time of the step's nominal duration, drawn from --seed",
    )
    g.add_argument(
        "--seed", type=int, default=0, metavar="N", help="seed of the noise and the random pushes, >= 0"
    )
    g.add_argument(
        "--step-edge",
        dest="step_edges",
        type=step_edge_argument,
        action="append",
        default=[],
        metavar="X:DH",
        help="a step in the ground, repeatable: at X m (> 0) from the initial stance foot the ground rises "
        f"by DH m (- drops; |DH| <= {MAX_STEP:g} m); with --slope-deg X and DH are along the slope and its "
        "normal",
    )
    g.add_argument(
        "--rough-ground",
        type=_finite,
        default=None,
        metavar="SIGMA",
        help=f"rough ground: blocks --block-width m wide from {ROUGH_START:g} m on (past the first step's "
        "landing), their height changing by N(0, SIGMA^2) m at every edge, SIGMA in "
        f"[0, {MAX_ROUGHNESS:g}] m, over {ROUGH_PER_STEP:g} m per step of --steps; added to the --step-edge "
        "steps",
    )
    lo, hi = BLOCK_WIDTH_RANGE
    g.add_argument(
        "--block-width",
        type=_finite,
        default=None,
        metavar="W",
        help=f"rough ground: the blocks' width in m, in [{lo:g}, {hi:g}] (default {BLOCK_WIDTH:g} m, about a "
        "third of the default gait's 0.765 m step)",
    )
    g.add_argument(
        "--ground-seed",
        type=int,
        default=None,
        metavar="N",
        help="rough ground: seed of the heights, >= 0 (default 0)",
    )


def _usage_error(parser: argparse.ArgumentParser, exc: DisturbanceError) -> NoReturn:
    parser.error(f"argument {OPTIONS.get(exc.field or '', 'disturbances')}: {exc}")


def disturbances_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Disturbances:
    """The :class:`lcw.analysis.disturbances.Disturbances` of the parsed options; a bad value ends with a
    usage error naming its option."""
    try:
        noise = None if args.noise is None else SensorNoise(*args.noise)
        return Disturbances(
            pushes=tuple(args.pushes),
            slope=math.radians(args.slope_deg),
            plant_torso_mass=args.plant_torso_mass,
            noise=noise,
            seed=args.seed,
            random_pushes=args.random_pushes,
            ground=ground_from_args(parser, args),
        )
    except DisturbanceError as exc:
        _usage_error(parser, exc)


def ground_from_args(parser: argparse.ArgumentParser, args: argparse.Namespace) -> Ground:
    """The :class:`lcw.model.ground.Ground` of ``--step-edge``, ``--rough-ground``, ``--block-width`` and
    ``--ground-seed`` (level ground without them); rough ground reaches
    :data:`lcw.model.ground.ROUGH_PER_STEP` m per step of ``args.steps`` (30 m without). A bad value, or
    ``--block-width``/``--ground-seed`` without ``--rough-ground``, ends with a usage error naming the
    option."""
    for name in ("block_width", "ground_seed"):
        if getattr(args, name) is not None and args.rough_ground is None:
            parser.error(f"argument {OPTIONS[name]}: only rough ground has it (add --rough-ground SIGMA)")
    try:
        ground = step_edges(args.step_edges) if args.step_edges else FLAT
        if args.rough_ground is not None:
            steps = getattr(args, "steps", None)
            rough = rough_ground(
                args.rough_ground,
                BLOCK_WIDTH if args.block_width is None else args.block_width,
                0 if args.ground_seed is None else args.ground_seed,
                length=30.0 if not steps else ROUGH_PER_STEP * steps,
            )
            ground = ground.plus(rough)
        return ground
    except DisturbanceError as exc:
        _usage_error(parser, exc)


def check_step_time(parser: argparse.ArgumentParser, disturbances: Disturbances, step_time: float) -> None:
    """A usage error (``--push``) if a push comes later in its step than ``step_time`` (s), the nominal step
    duration of the controller's orbit."""
    try:
        disturbances.check_step_time(step_time)
    except DisturbanceError as exc:
        _usage_error(parser, exc)
