"""Disturbances (the seed paper's future work) and how a run applies them: pushes, a ground slope, a plant
whose torso mass differs from the controller's model, and noise on the measured state; :class:`Disturbances`
is the set of them for one run, unknown to the controller.

- **Push**: an impulse P (N s, horizontal, + forward) on the torso mass or on the hip. With the stance foot
  pinned, the velocity jumps by ``dq+ - dq- = M^-1 J_p^T P`` (J_p: the point's 2x3 Jacobian), the impulsive
  analogue of eq. (4) with the push in place of the impact; the ground supplies the impulse
  ``Lambda = d(linear momentum) - P`` (reported, with its friction ratio: an ideal impulse has no time for
  gravity to load the foot, so the ratio says how short a push the foot would hold). Applied through
  :class:`lcw.sim.VelocityJump` at its time after the actual start of its step; the MuJoCo engine applies
  the same push as a constant horizontal force over a short window from that time
  (:mod:`lcw.engines.mujoco_pushes`), and measures the ground's impulse.
- **Slope**: ground inclined by gamma (rad, + downhill), :func:`lcw.model.variants.sloped_walker`: the
  plant is simulated in the slope's frame, where the ground is flat and gravity is tilted. The controller
  is unchanged: for it, the slope is an unknown tilt of gravity.
- **Torso mass**: the plant's torso mass differs from the controller's model
  (:func:`lcw.model.variants.walker_with`, through the URDF).
- **Noise**: the controller sees ``(q + n_q, dq + n_dq)``, Gaussian, redrawn every ``period`` s and held
  in between (a sampled sensor), with a fixed seed (:class:`NoisyController`).
- **Random pushes**: a push on every step (:class:`RandomPushes`), its impulse drawn from N(0, sigma^2) N s
  and its time from a uniform phase of the step, drawn from the run's seed.
- **Ground**: blocks at their own heights (:class:`lcw.model.ground.Ground`: step edges, rough ground), in
  the simulation's options (:attr:`lcw.sim.SimulationOptions.ground`): the swing foot lands on the block
  under it, or trips on a block's face. The controller is told nothing of it. With a slope the blocks are in
  the slope's frame.
- **Rough ground**: each run on its own rough ground drawn from the run's seed
  (:class:`lcw.analysis.rough.RoughGround`), added to the fixed ground.

The noise, the random pushes and the rough ground are the stochastic disturbances: each run gets its own
random draw, from the run's seed, which is what the metastability tools take
(:mod:`lcw.analysis.metastability`, :mod:`lcw.studies.mfpt`).

:mod:`lcw.analysis.recovery` runs them from a controller's orbit and judges the recovery.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import ArrayLike

from lcw.analysis.noise import NoisyController, SensorNoise
from lcw.analysis.rough import RoughGround
from lcw.errors import DisturbanceError
from lcw.model.ground import FLAT, Ground
from lcw.model.variants import plant_walker
from lcw.model.walker import Walker
from lcw.sim import JUMP_POINTS, Controller, SimulationOptions, SimulationResult, VelocityJump

ControllerBuilder = Callable[[Walker], Controller]
"""Builds a fresh controller on the given model walker."""

PUSH_POINTS = JUMP_POINTS
"""The points a push may act on: the torso mass and the hip."""

MAX_SLOPE_DEG = 10.0
"""The steepest slope a run may be given (deg, either way)."""


# ---------------------------------------------------------------------- pushes
def point_position(walker: Walker, q: np.ndarray, point: str) -> np.ndarray:
    """(x, y) of the hip or the torso mass relative to the stance foot (m)."""
    if point == "hip":
        return walker.hip_position(q)
    if point == "torso":
        return walker.torso_mass_position(q)
    raise DisturbanceError(f"push point must be one of {', '.join(PUSH_POINTS)}, got {point!r}", "pushes")


def point_jacobian(walker: Walker, q: np.ndarray, point: str, h: float = 1e-5) -> np.ndarray:
    """J_p = d(point position)/dq, 2x3 (m/rad), stance foot pinned, by central differences of the
    model's forward kinematics."""
    q = np.asarray(q, dtype=float)
    J = np.zeros((2, 3))
    for i in range(3):
        e = np.zeros(3)
        e[i] = h
        J[:, i] = (point_position(walker, q + e, point) - point_position(walker, q - e, point)) / (2 * h)
    return J


@dataclass(frozen=True)
class PushEffect:
    """The effect of an impulse P on the walker at (q, dq-).

    Attributes:
        dq_plus: velocity just after the push (rad/s).
        ground_impulse: (Lambda_x, Lambda_y) the ground's impulse on the stance foot (N s).
        ground_friction_ratio: |Lambda_x| / Lambda_y (inf if Lambda_y <= 0).
    """

    dq_plus: np.ndarray
    ground_impulse: np.ndarray
    ground_friction_ratio: float


def push_effect(walker: Walker, q: np.ndarray, dq: np.ndarray, point: str, impulse: ArrayLike) -> PushEffect:
    """Velocity jump ``M^-1 J_p^T P`` and the ground's reaction impulse for a push P (N s) on ``point``."""
    q = np.asarray(q, dtype=float)
    dq = np.asarray(dq, dtype=float)
    P = np.asarray(impulse, dtype=float)
    J = point_jacobian(walker, q, point)
    ddq = np.linalg.solve(walker.mass_matrix(q), J.T @ P)
    # linear momentum of the walker = Me[3:, :3] dq (rows x_f, y_f of the extended mass matrix)
    coupling = walker.extended_mass_matrix(q)[3:, :3]
    lam = coupling @ ddq - P
    ratio = abs(lam[0]) / lam[1] if lam[1] > 0.0 else math.inf
    return PushEffect(dq + ddq, lam, ratio)


@dataclass(frozen=True)
class Push:
    """A horizontal push.

    Attributes:
        point: "torso" (the torso mass) or "hip".
        impulse: horizontal impulse (N s), + forward (walking direction), - backward; horizontal in the world
            also on a slope (:meth:`vector`).
        step: index of the step in which it acts, >= 0.
        time: time after that step's actual start (s), > 0 (the simulator's :class:`lcw.sim.VelocityJump`); a
            step that ends sooner never gets the push.

    Raises :class:`lcw.errors.DisturbanceError` (field "pushes") for an unknown point, a non-finite impulse, a
    negative step or a time <= 0.
    """

    point: str
    impulse: float
    step: int = 1
    time: float = 0.4

    def __post_init__(self) -> None:
        if self.point not in PUSH_POINTS:
            raise DisturbanceError(
                f"push point must be one of {', '.join(PUSH_POINTS)}, got {self.point!r}", "pushes"
            )
        if not math.isfinite(self.impulse):
            raise DisturbanceError(f"push impulse must be finite (N s), got {self.impulse}", "pushes")
        if not (isinstance(self.step, (int, np.integer)) and self.step >= 0):
            raise DisturbanceError(f"push step must be an integer >= 0, got {self.step}", "pushes")
        if not (math.isfinite(self.time) and self.time > 0.0):
            raise DisturbanceError(
                f"push time must be > 0 s after the start of its step, got {self.time} s", "pushes"
            )

    def vector(self, walker: Walker) -> np.ndarray:
        """The impulse (N s) in the frame of ``walker``: (P, 0) on level ground, rotated into the slope's
        frame (x along the ground) on a slope, so that the push stays horizontal."""
        return self.impulse * np.array([math.cos(walker.slope), math.sin(walker.slope)])

    def jump(self, walker: Walker, log: list[PushEffect] | None = None) -> VelocityJump:
        """The :class:`lcw.sim.VelocityJump` of this push on ``walker`` (the plant): lcw's simulator jumps
        the velocity by :func:`push_effect`; the jump also carries the point and the impulse (in the plant's
        frame), which the MuJoCo engine applies as a force over a short window
        (:mod:`lcw.engines.mujoco_pushes`)."""
        impulse = self.vector(walker)

        def apply(q: np.ndarray, dq: np.ndarray) -> np.ndarray:
            eff = push_effect(walker, q, dq, self.point, impulse)
            if log is not None:
                log.append(eff)
            return eff.dq_plus

        return VelocityJump(self.step, self.time, apply, self.point, (float(impulse[0]), float(impulse[1])))

    def describe(self) -> str:
        """E.g. "push +5 N s on the hip at 0.400 s of step 1"."""
        return f"push {self.impulse:+g} N s on the {self.point} at {self.time:.3f} s of step {self.step}"


RANDOM_PUSH_STREAM = 1
"""The random pushes draw from ``numpy.random.default_rng((seed, RANDOM_PUSH_STREAM))``, a stream apart from
the noise's ``default_rng(seed)``, so that adding pushes to a noisy run leaves its noise as it was."""


@dataclass(frozen=True)
class RandomPushes:
    """A horizontal push on every step, drawn from the run's seed.

    Step k (from 0) gets a :class:`Push` on ``point`` with an impulse from N(0, sigma^2) N s (+ forward) at
    ``u_k T`` s after the step's actual start, u_k uniform in (0, 1] and T the nominal step duration of the
    controller's orbit; a step that ends sooner does not get its push. The draws of step k do not depend on
    the number of steps of the run (the draws go step by step: impulse, then phase), so a shorter run walks
    the first steps of a longer one.

    Attributes:
        sigma: standard deviation of the impulse (N s), > 0.
        point: "torso" (the torso mass) or "hip".

    Raises :class:`lcw.errors.DisturbanceError` (field "random_pushes") for an unknown point or a sigma that
    is not > 0.
    """

    sigma: float
    point: str = "hip"

    def __post_init__(self) -> None:
        if self.point not in PUSH_POINTS:
            raise DisturbanceError(
                f"random push point must be one of {', '.join(PUSH_POINTS)}, got {self.point!r}",
                "random_pushes",
            )
        if not (math.isfinite(self.sigma) and self.sigma > 0.0):
            raise DisturbanceError(
                f"random push sigma must be > 0 N s, got {self.sigma} N s", "random_pushes"
            )

    def draw(self, seed: int, steps: int, step_time: float) -> tuple[Push, ...]:
        """The pushes of steps 0 to ``steps - 1`` of a run with ``seed`` whose orbit's step lasts
        ``step_time`` s."""
        if not (math.isfinite(step_time) and step_time > 0.0):
            raise DisturbanceError(
                f"random pushes need the nominal step duration > 0 s, got {step_time} s", "random_pushes"
            )
        rng = np.random.default_rng((int(seed), RANDOM_PUSH_STREAM))
        pushes = []
        for k in range(int(steps)):
            impulse = float(rng.normal(0.0, self.sigma))
            phase = 1.0 - float(rng.random())  # in (0, 1]
            pushes.append(Push(self.point, impulse, k, phase * step_time))
        return tuple(pushes)

    def describe(self) -> str:
        """E.g. "random pushes N(0, (2 N s)^2) on the hip at a uniform phase of every step"."""
        return (
            f"random pushes N(0, ({self.sigma:g} N s)^2) on the {self.point} at a uniform phase of every step"
        )


# ---------------------------------------------------------------------- the set of one run
@dataclass(frozen=True)
class Disturbances:
    """The disturbances of one run, all unknown to the controller (which keeps its nominal model).

    Attributes:
        pushes: the pushes (:class:`Push`), in any order.
        slope: ground slope (rad, + downhill), at most :data:`MAX_SLOPE_DEG` either way.
        plant_torso_mass: the simulated walker's torso mass (kg), > 0; None: the controller's model's.
        noise: noise on the measured state (:class:`SensorNoise`), or None.
        random_pushes: a random push on every step (:class:`RandomPushes`), or None.
        seed: seed of the noise, of the random pushes and of the rough ground (an integer >= 0).
        ground: the fixed ground (:class:`lcw.model.ground.Ground`; default lcw's level ground), in the
            slope's frame on a slope.
        rough: rough ground drawn from the seed (:class:`lcw.analysis.rough.RoughGround`), or None; the
            run walks on ``ground`` plus it (:meth:`walked_ground`).

    The random pushes need the run's steps and its orbit's step duration, the rough ground the run's steps:
    :meth:`simulation` and :meth:`random_push_records` take them.

    Raises :class:`lcw.errors.DisturbanceError` naming the field, the value and its unit.
    """

    pushes: tuple[Push, ...] = ()
    slope: float = 0.0
    plant_torso_mass: float | None = None
    noise: SensorNoise | None = None
    seed: int = 0
    random_pushes: RandomPushes | None = None
    ground: Ground = FLAT
    rough: RoughGround | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "pushes", tuple(self.pushes))
        if not isinstance(self.ground, Ground):
            raise DisturbanceError(f"ground must be a lcw.model.ground.Ground, got {self.ground!r}", "ground")
        if not all(isinstance(p, Push) for p in self.pushes):
            raise DisturbanceError(f"pushes must be Push objects, got {self.pushes!r}", "pushes")
        if not (math.isfinite(self.slope) and abs(self.slope) <= math.radians(MAX_SLOPE_DEG) + 1e-15):
            raise DisturbanceError(
                f"slope {math.degrees(self.slope):g} deg is beyond +-{MAX_SLOPE_DEG:g} deg", "slope"
            )
        mass = self.plant_torso_mass
        if mass is not None and not (math.isfinite(mass) and mass > 0.0):
            raise DisturbanceError(f"plant torso mass must be > 0 kg, got {mass} kg", "plant_torso_mass")
        if not (isinstance(self.seed, (int, np.integer)) and self.seed >= 0):
            raise DisturbanceError(f"seed must be an integer >= 0, got {self.seed}", "seed")
        if self.random_pushes is not None and not isinstance(self.random_pushes, RandomPushes):
            raise DisturbanceError(
                f"random_pushes must be a RandomPushes, got {self.random_pushes!r}", "random_pushes"
            )
        if self.rough is not None and not isinstance(self.rough, RoughGround):
            raise DisturbanceError(f"rough must be a RoughGround, got {self.rough!r}", "rough")

    @property
    def none(self) -> bool:
        """True if the run is undisturbed (the seed alone does nothing)."""
        return (
            not self.pushes
            and self.slope == 0.0
            and self.plant_torso_mass is None
            and self.noise is None
            and self.random_pushes is None
            and self.ground.level
            and self.rough is None
        )

    def check_step_time(self, step_time: float) -> None:
        """Raise :class:`lcw.errors.DisturbanceError` if a push comes later in its step than ``step_time``
        (s), the nominal step duration of the controller's orbit."""
        for i, p in enumerate(self.pushes):
            if p.time > step_time:
                raise DisturbanceError(
                    f"push {i + 1} at {p.time:g} s is past the step: the controller's nominal step lasts "
                    f"{step_time:.4f} s",
                    "pushes",
                )

    def plant(self, model: Walker) -> Walker:
        """The simulated walker: ``model`` with the plant's torso mass, on the slope (``model`` itself when
        neither is set)."""
        if self.slope == 0.0 and self.plant_torso_mass in (None, model.params.MT):
            return model
        params = (
            model.params if self.plant_torso_mass is None else model.params.replace(MT=self.plant_torso_mass)
        )
        return plant_walker(params, self.slope)

    def drawn_pushes(self, steps: int | None, step_time: float | None) -> tuple[Push, ...]:
        """The random pushes of a run of ``steps`` steps on an orbit whose step lasts ``step_time`` s (none
        without :attr:`random_pushes`; raises :class:`lcw.errors.DisturbanceError` if they are set and
        ``steps`` or ``step_time`` is not given)."""
        if self.random_pushes is None:
            return ()
        if steps is None or step_time is None:
            raise DisturbanceError(
                "random pushes need the run's steps and its orbit's step duration", "random_pushes"
            )
        return self.random_pushes.draw(int(self.seed), steps, step_time)

    def walked_ground(self, steps: int | None) -> Ground:
        """The ground of a run of ``steps`` steps: :attr:`ground`, plus with :attr:`rough` the rough ground
        drawn from the seed (:meth:`lcw.analysis.rough.RoughGround.draw`; raises
        :class:`lcw.errors.DisturbanceError` if it is set and ``steps`` is not given)."""
        if self.rough is None:
            return self.ground
        if steps is None:
            raise DisturbanceError("rough ground needs the run's steps", "rough")
        drawn = self.rough.draw(int(self.seed), steps)
        return drawn if self.ground == FLAT else self.ground.plus(drawn)

    def simulation(
        self, plant: Walker, base: SimulationOptions, steps: int | None = None, step_time: float | None = None
    ) -> SimulationOptions:
        """``base`` with the pushes (on ``plant``) added to its velocity jumps, the random pushes of a run
        of ``steps`` steps on an orbit whose step lasts ``step_time`` s (:meth:`drawn_pushes`) after them, on
        the ground of the run (:meth:`walked_ground`; ``base``'s own when that is level)."""
        pushes = self.pushes + self.drawn_pushes(steps, step_time)
        walked = self.walked_ground(steps)
        ground = base.ground if walked.level else walked
        return replace(base, jumps=base.jumps + tuple(p.jump(plant) for p in pushes), ground=ground)

    def measured(self, controller: Controller) -> Controller:
        """The controller as the run drives it: behind :class:`NoisyController` if there is noise."""
        if self.noise is None:
            return controller
        n = self.noise
        return NoisyController(controller, n.sigma_q, n.sigma_dq, n.hold, int(self.seed))

    def push_records(
        self,
        plant: Walker,
        result: SimulationResult,
        options: SimulationOptions,
        steps: int | None = None,
        step_time: float | None = None,
    ) -> list[dict]:
        """What became of each push in ``result`` (simulated with ``options`` = :meth:`simulation`, with the
        same ``steps`` and ``step_time``): the engine, when it acted (``at_s``, s from the run's start), over
        what window (``window_s``: 0 for lcw's instantaneous jump, the force's window on MuJoCo) and the
        ground's impulse on the stance foot (N s: the rigid model's for a jump, MuJoCo's measured one over
        the window), or why it did not."""
        drawn = len(self.drawn_pushes(steps, step_time))
        return self._records(plant, result, options, self.pushes, len(options.jumps) - drawn)

    def random_push_records(
        self,
        plant: Walker,
        result: SimulationResult,
        options: SimulationOptions,
        steps: int | None = None,
        step_time: float | None = None,
    ) -> list[dict]:
        """:meth:`push_records` of the random pushes (empty without them)."""
        drawn = self.drawn_pushes(steps, step_time)
        return self._records(plant, result, options, drawn, len(options.jumps))

    @staticmethod
    def _records(
        plant: Walker,
        result: SimulationResult,
        options: SimulationOptions,
        pushes: tuple[Push, ...],
        end: int,
    ) -> list[dict]:
        """The records of ``pushes``, whose jumps are the last ones of ``options.jumps`` before index
        ``end``."""
        first = end - len(pushes)
        acted = {j.index - first: j for j in result.jumps if first <= j.index < end}
        out = []
        for i, p in enumerate(pushes):
            entry = {"point": p.point, "impulse_Ns": p.impulse, "step": p.step, "time_s": p.time}
            j = acted.get(i)
            entry["engine"] = result.engine
            if j is not None and j.ground_impulse is not None:  # a force over a window, the ground measured
                lam = np.asarray(j.ground_impulse, dtype=float)
                entry.update(
                    applied=True,
                    at_s=j.t,
                    window_s=j.window,
                    ground_impulse_Ns=lam.tolist(),
                    ground_friction_ratio=abs(lam[0]) / lam[1] if lam[1] > 0.0 else math.inf,
                )
            elif j is not None:
                eff = push_effect(plant, j.q, j.dq_before, p.point, p.vector(plant))
                entry.update(
                    applied=True,
                    at_s=j.t,
                    window_s=0.0,
                    ground_impulse_Ns=eff.ground_impulse.tolist(),
                    ground_friction_ratio=eff.ground_friction_ratio,
                )
            elif p.step < len(result.steps):
                entry.update(
                    applied=False, why=f"step {p.step} ended after {result.steps[p.step].duration:.4f} s"
                )
            else:
                entry.update(applied=False, why=f"the run ended before step {p.step} ({result.status})")
            out.append(entry)
        return out

    def as_dict(self, model: Walker, steps: int | None = None) -> dict:
        """JSON-ready, with the controller's model torso mass for reference; "ground" is the ground of a run
        of ``steps`` steps (:meth:`walked_ground`), the fixed ground alone without ``steps``, and
        "rough_ground" the rough ground's parameters (None without)."""
        n = self.noise
        return {
            "pushes": [
                {"point": p.point, "impulse_Ns": p.impulse, "step": p.step, "time_s": p.time}
                for p in self.pushes
            ],
            "slope_deg": math.degrees(self.slope),
            "plant_torso_mass_kg": model.params.MT
            if self.plant_torso_mass is None
            else self.plant_torso_mass,
            "model_torso_mass_kg": model.params.MT,
            "noise": None
            if n is None
            else {"sigma_q_rad": n.sigma_q, "sigma_dq_rad_per_s": n.sigma_dq, "hold_s": n.hold},
            "random_pushes": None
            if self.random_pushes is None
            else {"sigma_Ns": self.random_pushes.sigma, "point": self.random_pushes.point},
            "seed": int(self.seed),
            "ground": (self.ground if steps is None else self.walked_ground(steps)).to_json(),
            "rough_ground": None if self.rough is None else self.rough.as_dict(),
        }

    def describe(self, model: Walker) -> str:
        """One line for a run's summary ("none" when undisturbed)."""
        parts = [p.describe() for p in self.pushes]
        if self.slope:
            parts.append(
                f"slope {math.degrees(self.slope):+g} deg ({'downhill' if self.slope > 0 else 'uphill'})"
            )
        if self.plant_torso_mass is not None:
            parts.append(
                f"plant torso mass {self.plant_torso_mass:g} kg (controller's model {model.params.MT:g} kg)"
            )
        if self.noise is not None:
            n = self.noise
            parts.append(
                f"noise {n.sigma_q:g} rad / {n.sigma_dq:g} rad/s held {1e3 * n.hold:g} ms "
                f"(seed {int(self.seed)})"
            )
        if self.random_pushes is not None:
            parts.append(f"{self.random_pushes.describe()} (seed {int(self.seed)})")
        if not self.ground.level:
            parts.append(self.ground.describe())
        if self.rough is not None:
            parts.append(f"{self.rough.describe()} (seed {int(self.seed)})")
        return "; ".join(parts) if parts else "none"
