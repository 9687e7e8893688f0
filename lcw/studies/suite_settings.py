"""The settings of the disturbance comparison (``scripts/disturb.py --suite``, :mod:`lcw.studies.comparison`):
what it runs, how much, and how it judges. Every number of the suite is a range-checked field of
:class:`SuiteSettings`; the rows are built from them by :func:`lcw.studies.comparison.suite_rows`. The engine
its walks run on is a :class:`SuiteEngine`, a field of each case."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from lcw.analysis.disturbances import MAX_SLOPE_DEG, PUSH_POINTS
from lcw.errors import DisturbanceError, EngineError
from lcw.model.ground import MAX_STEP
from lcw.model.parameters import LIMITS
from lcw.sim import SimulationOptions

if TYPE_CHECKING:
    from lcw.engines import Engine, MujocoSettings

ENGINES = ("lcw", "mujoco")
"""The engines the suite's walks run on: lcw's rigid simulator, MuJoCo (:mod:`lcw.engines`)."""

KINDS = (
    "push",
    "slope",
    "mass",
    "noise",
    "mixture",
    "speed-push",
    "double-push",
    "push-train",
    "step-down",
    "step-up",
)
"""The row sets of the suite: the push envelope per point and direction, the persistent disturbances (slope,
plant torso mass), sensor noise, the combinations (mixtures of everything at once, a push during a speed
change, two pushes in consecutive steps, a push on every step), and a single step down or up in the ground,
unknown to the controller, at several positions within a step."""

DIRECTIONS = {"forward": 1.0, "backward": -1.0}
SHORT = {"forward": "fwd", "backward": "back"}
MAX_POSITION = 1.0
"""The farthest a ground row's edge may lie ahead of its step's stance foot (m): past a step of the walker."""
PUSH_SCANS = ("envelope", "minimum")
"""How a push row scans its phases (:func:`lcw.analysis.envelope.scan_envelope`): every phase to its own first
failure, or every phase only up to the smallest first failure (the minimum exact, the other phases' figures
lower bounds)."""


@dataclass(frozen=True)
class Mixture:
    """The signs of one mixture row: slope (+1 downhill), plant torso mass (+1 heavier), the push's point and
    direction (+1 forward)."""

    slope: int
    mass: int
    point: str
    direction: int


MIXTURES = (Mixture(+1, +1, "hip", +1), Mixture(-1, -1, "torso", -1), Mixture(+1, -1, "torso", +1))
"""Downhill with a heavier torso and a forward push on the hip; uphill, lighter, backward on the torso;
downhill, lighter, forward on the torso."""

PushSpec = tuple[str, float]
"""A push of a combination row: (point, impulse N s, + forward)."""


def _half_steps(low: float, high: float, skip: float) -> tuple[float, ...]:
    """``low, low + 0.5, ..., high`` without ``skip``."""
    n = round((high - low) / 0.5)
    return tuple(low + 0.5 * k for k in range(n + 1) if abs(low + 0.5 * k - skip) > 1e-9)


@dataclass(frozen=True)
class SuiteSettings:
    """What the suite runs (:mod:`lcw.studies.comparison`).

    Attributes:
        kinds: the row sets, of :data:`KINDS`.
        steps: steps per walk (pushes: at most; a recovered push stops once back on the orbit), >= 2.
        tol: recovery tolerance on the section state (rad, rad/s), > 0.
        torque_limit: the peak |u| of a passed case (N m), > 0.
        speed_tolerance: relative speed change of a passed slope or mass row, > 0.
        push_points: the points pushed, of :data:`lcw.analysis.disturbances.PUSH_POINTS`.
        push_directions: "forward", "backward".
        push_times: the push phases (s after the start of ``push_step``, for a nominal step of
            ``reference_step`` s, scaled down for shorter steps), at least one, in (0, reference_step].
        push_step: the step pushed (and the first step of the combinations' pushes), >= 0;
            reference_step: the nominal step duration of ``push_times`` (s).
        resolution: the impulse grid's spacing (N s); max_push: its largest impulse (N s), at least the
            resolution.
        push_scan: of :data:`PUSH_SCANS`.
        unlimited: also the envelope without the torque limit (the same walks, judged without it).
        slopes_deg: the slopes (deg, + downhill, within +-10); torso_masses: the plant's torso masses (kg).
        noise_levels: (rad, rad/s) pairs; seeds: noise seeds 0..seeds-1 per level.
        mixtures: sign combinations; mixture_slope_deg (deg), mixture_mass (relative), mixture_noise (rad,
            rad/s), mixture_push (N s) at mixture_push_time (s): their magnitudes.
        speed_changes: (speed before, speed after) (m/s) of the speed-change rows, speeds of the RHC's gait
            family; speed_change_step: the step from which the second speed is commanded, >= 1;
            speed_pushes: the pushes (:data:`PushSpec`), each in the change's step and in the step after, at
            speed_push_time (s); command_tolerance: the relative error of the last step's speed from the
            command of a passed row, > 0.
        double_pushes: pairs of pushes, the first in ``push_step``, the second in the step after, both at
            double_push_time (s).
        train_pushes: pushes each given on ``train_length`` consecutive steps from ``push_step`` (>= 1), at
            train_time (s) of every one.
        ground_step: the step (>= 1) whose stance foot the ground rows' edges are measured from, on the
            controller's orbit (k times its step length from the first stance foot);
            ground_positions: the edges' distances ahead of that stance foot (m, in (0, 1]);
            step_downs, step_ups: the heights of the single steps (m, in (0, 0.25]), a row per height and
            position (a "step-down" or "step-up" row).
        simulation: simulator options (None: the defaults).

    Raises :class:`lcw.errors.DisturbanceError` naming the field for a value out of range.
    """

    kinds: tuple[str, ...] = KINDS
    steps: int = 30
    tol: float = 1e-3
    torque_limit: float = LIMITS.u_max
    speed_tolerance: float = 0.15
    push_points: tuple[str, ...] = ("hip", "torso")
    push_directions: tuple[str, ...] = ("forward", "backward")
    push_times: tuple[float, ...] = (0.05, 0.15, 0.25, 0.35, 0.45, 0.55, 0.65, 0.75)
    push_step: int = 1
    reference_step: float = 0.8
    resolution: float = 0.5
    max_push: float = 40.0
    push_scan: str = "envelope"
    unlimited: bool = False
    slopes_deg: tuple[float, ...] = _half_steps(-4.0, 4.0, 0.0)
    torso_masses: tuple[float, ...] = _half_steps(7.0, 13.0, 10.0)
    noise_levels: tuple[tuple[float, float], ...] = ((1e-3, 1e-2), (3e-3, 3e-2), (5e-3, 5e-2))
    seeds: int = 5
    mixtures: tuple[Mixture, ...] = MIXTURES
    mixture_slope_deg: float = 1.0
    mixture_mass: float = 0.08
    mixture_noise: tuple[float, float] = (1e-3, 1e-2)
    mixture_push: float = 3.0
    mixture_push_time: float = 0.4
    speed_changes: tuple[tuple[float, float], ...] = ((0.8, 1.2), (1.2, 0.8))
    speed_change_step: int = 2
    speed_pushes: tuple[PushSpec, ...] = (("torso", -5.0), ("hip", 5.0))
    speed_push_time: float = 0.3
    command_tolerance: float = 0.02
    double_pushes: tuple[tuple[PushSpec, PushSpec], ...] = (
        (("torso", -12.0), ("torso", -12.0)),
        (("hip", 15.0), ("hip", 15.0)),
        (("hip", 15.0), ("torso", -12.0)),
    )
    double_push_time: float = 0.4
    train_pushes: tuple[PushSpec, ...] = (("torso", -8.0), ("torso", 8.0), ("hip", 8.0), ("hip", -8.0))
    train_length: int = 10
    train_time: float = 0.4
    ground_step: int = 2
    ground_positions: tuple[float, ...] = (0.1, 0.3, 0.5, 0.7)
    step_downs: tuple[float, ...] = (0.01, 0.02, 0.03, 0.05)
    step_ups: tuple[float, ...] = (0.005, 0.01, 0.02, 0.03)
    simulation: SimulationOptions | None = None

    def __post_init__(self) -> None:
        bad = [k for k in self.kinds if k not in KINDS]
        combination_pushes = [
            *self.speed_pushes,
            *(p for pair in self.double_pushes for p in pair),
            *self.train_pushes,
        ]
        checks = {
            "kinds": not bad,
            "steps": _integer(self.steps, 2),
            "push_step": _integer(self.push_step, 0),
            "push_points": all(p in PUSH_POINTS for p in self.push_points),
            "push_directions": all(d in DIRECTIONS for d in self.push_directions),
            "push_times": bool(self.push_times)
            and all(_in_step(t, self.reference_step) for t in self.push_times),
            "push_scan": self.push_scan in PUSH_SCANS,
            "max_push": math.isfinite(self.max_push) and self.max_push >= self.resolution,
            "slopes_deg": all(math.isfinite(d) and abs(d) <= MAX_SLOPE_DEG for d in self.slopes_deg),
            "torso_masses": all(math.isfinite(m) and m > 0.0 for m in self.torso_masses),
            "noise_levels": all(len(n) == 2 and all(v >= 0.0 for v in n) for n in self.noise_levels),
            "seeds": _integer(self.seeds, 1),
            "speed_changes": all(
                len(c) == 2 and all(math.isfinite(v) and v > 0.0 for v in c) for c in self.speed_changes
            ),
            "speed_change_step": _integer(self.speed_change_step, 1),
            "speed_pushes": all(_push_spec(p) for p in self.speed_pushes),
            "double_pushes": all(len(pair) == 2 for pair in self.double_pushes)
            and all(_push_spec(p) for p in combination_pushes),
            "train_pushes": all(_push_spec(p) for p in self.train_pushes),
            "train_length": _integer(self.train_length, 1),
            "ground_step": _integer(self.ground_step, 1),
            "ground_positions": bool(self.ground_positions)
            and all(_number(x) and 0.0 < x <= MAX_POSITION for x in self.ground_positions),
            "step_downs": all(_number(h) and 0.0 < h <= MAX_STEP for h in self.step_downs),
            "step_ups": all(_number(h) and 0.0 < h <= MAX_STEP for h in self.step_ups),
        }
        for name in ("speed_push_time", "double_push_time", "train_time", "mixture_push_time"):
            checks[name] = _in_step(getattr(self, name), self.reference_step)
        for name in (
            "tol",
            "torque_limit",
            "speed_tolerance",
            "reference_step",
            "resolution",
            "mixture_push",
            "command_tolerance",
        ):
            checks[name] = math.isfinite(getattr(self, name)) and getattr(self, name) > 0.0
        for name, ok in checks.items():
            if not ok:
                raise DisturbanceError(
                    f"SuiteSettings.{name} is out of range (lcw.studies.suite_settings): "
                    f"{getattr(self, name)!r}",
                    name,
                )

    def push_time(self, nominal: float, step_time: float) -> float:
        """The push time (s) for a controller whose nominal step lasts ``step_time`` s: ``nominal`` scaled by
        min(1, step_time / reference_step)."""
        return nominal * min(1.0, step_time / self.reference_step)


def _number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def _integer(value: object, low: int) -> bool:
    return isinstance(value, int) and not isinstance(value, bool) and value >= low


def _in_step(t: object, step: float) -> bool:
    return isinstance(t, (int, float)) and math.isfinite(t) and 0.0 < t <= step


def _push_spec(p: object) -> bool:
    return (
        isinstance(p, (tuple, list))
        and len(p) == 2
        and p[0] in PUSH_POINTS
        and isinstance(p[1], (int, float))
        and math.isfinite(p[1])
    )


@dataclass(frozen=True)
class SuiteEngine:
    """The engine every walk of a suite's case runs on (a field of the case: small, picklable, and in the
    sweep table's columns), also what the scripts' engine options make (:mod:`lcw.cli.engine_args`): lcw's
    rigid simulator (:func:`lcw.sim.simulate`) or MuJoCo (:class:`lcw.engines.MujocoEngine` with the default
    :class:`lcw.engines.MujocoSettings` but the control rate and the overrides). Each disturbance keeps its
    one description (:class:`lcw.analysis.disturbances.Disturbances`), which the engine applies: on MuJoCo a
    push is a force over a short window (:mod:`lcw.engines.mujoco_pushes`), a slope tilts gravity, a ground
    row's step is a box.

    Attributes:
        name: of :data:`ENGINES`.
        control_rate: MuJoCo's control ticks per second (Hz; None: MuJoCo's default, given here as the number
            so that both spellings are the same case; an override of ``control_rate`` sets it too); lcw's
            engine has none.
        overrides: changes of MuJoCo's settings by dotted path, applied in order after the control rate
            (:func:`lcw.config.with_overrides`, the scripts' ``--engine-set``), e.g.
            ``("impact_law.saturation=scale",)``; lcw's engine has none.

    Raises :class:`lcw.errors.EngineError` for an unknown engine, a control rate or overrides on lcw's
    engine, or settings MuJoCo's settings refuse (the message names the override's path; a tick must be a
    whole number of MuJoCo steps)."""

    name: str = "lcw"
    control_rate: float | None = None
    overrides: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.name not in ENGINES:
            raise EngineError(f"the suite's engine must be one of {', '.join(ENGINES)}, got {self.name!r}")
        if isinstance(self.overrides, str) or not all(isinstance(o, str) for o in self.overrides):
            raise EngineError(f"the engine's overrides must be PATH=VALUE texts, got {self.overrides!r}")
        object.__setattr__(self, "overrides", tuple(o.strip() for o in self.overrides))
        if self.name == "lcw":
            if self.control_rate is not None:
                raise EngineError("only the MuJoCo engine has a control rate (lcw's simulator integrates)")
            if self.overrides:
                raise EngineError("only the MuJoCo engine has settings to override (lcw's has none here)")
            return
        rate = self.mujoco_settings().control_rate
        object.__setattr__(self, "control_rate", float(rate))

    def mujoco_settings(self) -> MujocoSettings:
        """The :class:`lcw.engines.MujocoSettings` of a MuJoCo engine (the defaults but the control rate and
        the overrides)."""
        from lcw.config import with_overrides
        from lcw.engines import MujocoSettings

        base = (
            MujocoSettings() if self.control_rate is None else MujocoSettings(control_rate=self.control_rate)
        )
        return with_overrides(base, self.overrides, EngineError)

    def build(self) -> Engine | None:
        """The engine of :func:`lcw.walks.run_walk` and :mod:`lcw.analysis.recovery` (None: lcw's own)."""
        if self.name == "lcw":
            return None
        from lcw.engines import MujocoEngine

        return MujocoEngine(self.mujoco_settings())

    def check(self) -> None:
        """Raise :class:`lcw.errors.EngineError` if the engine cannot run here (MuJoCo not installed), before
        any case is run."""
        if self.name == "mujoco":
            from lcw.engines.mujoco_model import import_mujoco

            import_mujoco()

    @property
    def label(self) -> str:
        """E.g. "lcw", "mujoco (1000 Hz control)", "mujoco (1000 Hz control, impact_law.saturation=scale)"."""
        if self.control_rate is None:
            return self.name
        return f"{self.name} ({', '.join((f'{self.control_rate:g} Hz control', *self.overrides))})"

    def columns(self) -> dict:
        """The case's columns in a sweep table: ``engine``, ``control_rate_Hz``, and ``engine_overrides`` when
        there are overrides (so that the cases on MuJoCo's defaults keep the keys they had without)."""
        overrides = {"engine_overrides": list(self.overrides)} if self.overrides else {}
        return {"engine": self.name, "control_rate_Hz": self.control_rate, **overrides}

    def as_dict(self) -> dict:
        """JSON-ready: the name, the control rate, the overrides and MuJoCo's settings in full (None on lcw's
        engine; the impact law's fields with its ``type``)."""
        mj: dict | None = None
        if self.name != "lcw":
            settings = self.mujoco_settings()
            mj = {k: _plain(v) for k, v in dataclasses.asdict(settings).items()}
            law = mj["impact_law"] if isinstance(mj["impact_law"], dict) else {}
            mj["impact_law"] = {"type": type(settings.impact_law).__name__, **law}
        return {
            "name": self.name,
            "control_rate_Hz": self.control_rate,
            "overrides": list(self.overrides),
            "mujoco_settings": mj,
        }


def _plain(x: object) -> object:
    """Numbers, strings and None as they are, containers item by item, anything else as its text."""
    if x is None or isinstance(x, (bool, int, float, str)):
        return x
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    return repr(x)
