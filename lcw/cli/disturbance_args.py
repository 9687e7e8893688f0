"""The disturbance options of the scripts: ``--push POINT:IMPULSE:STEP:TIME`` (repeatable),
``--slope-deg DEG``, ``--plant-torso-mass KG``, ``--noise SIGMA_Q SIGMA_DQ``, ``--random-push POINT:SIGMA``
and ``--seed N``, made into one :class:`lcw.analysis.disturbances.Disturbances`; a bad value is a usage error
(exit status 2) naming the option.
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

OPTIONS = {
    "pushes": "--push",
    "slope": "--slope-deg",
    "plant_torso_mass": "--plant-torso-mass",
    "noise": "--noise",
    "random_pushes": "--random-push",
    "seed": "--seed",
}
"""The option of each field of :class:`lcw.analysis.disturbances.Disturbances`."""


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
        )
    except DisturbanceError as exc:
        _usage_error(parser, exc)


def check_step_time(parser: argparse.ArgumentParser, disturbances: Disturbances, step_time: float) -> None:
    """A usage error (``--push``) if a push comes later in its step than ``step_time`` (s), the nominal step
    duration of the controller's orbit."""
    try:
        disturbances.check_step_time(step_time)
    except DisturbanceError as exc:
        _usage_error(parser, exc)
