"""What a simulation records: one :class:`StepRecord` per step, the sampled :class:`Trajectory`, and the
:class:`SimulationResult` with the status that ends the run."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from lcw.model.impact import ImpactResult


@dataclass(frozen=True)
class StepRecord:
    """One step of the walk, from the start of a single-support phase to the impact that ends it.

    Attributes:
        index: step number, 0 for the first.
        t_start: time of the step's start (s); duration: its length (s).
        q_start, dq_start: state at the start (post-impact of the previous step, relabeled).
        q_pre, dq_pre: state just before the impact that ends the step (rad, rad/s).
        q_post, dq_post: state just after it, relabeled (eq. 8).
        impulse: (F_x, F_y) ground impulse on the landing foot (N s).
        impulse_friction_ratio: |F_x / F_y| of the impulse.
        trailing_foot_velocity: (vx, vy) of the trailing foot just after impact (m/s); vy > 0 lifts off.
        min_normal_force: smallest stance normal force F_y over the step's samples (N).
        max_friction_ratio: largest |F_x / F_y| over the step's samples.
        max_abs_torque: largest (|u1|, |u2|) over the step's samples (N m).
        stance_foot_x: world x of the stance foot during the step (m).
        step_length: distance from the stance foot to the landing foot (m).
        stance_foot_y: world height of the stance foot during the step (m): the height of its block
            (:class:`lcw.model.ground.Ground`; 0 on lcw's level ground).
        step_height: the landing foot's block height less the stance foot's (m, + up): the height change
            under the new stance foot.
    """

    index: int
    t_start: float
    duration: float
    q_start: np.ndarray
    dq_start: np.ndarray
    q_pre: np.ndarray
    dq_pre: np.ndarray
    q_post: np.ndarray
    dq_post: np.ndarray
    impulse: np.ndarray
    impulse_friction_ratio: float
    trailing_foot_velocity: np.ndarray
    min_normal_force: float
    max_friction_ratio: float
    max_abs_torque: np.ndarray
    stance_foot_x: float
    step_length: float
    stance_foot_y: float = 0.0
    step_height: float = 0.0

    @property
    def landing_foot(self) -> tuple[float, float]:
        """World (x, y) of the landing foot, the next step's stance foot (m)."""
        return self.stance_foot_x + self.step_length, self.stance_foot_y + self.step_height


@dataclass(frozen=True)
class JumpRecord:
    """A velocity jump (:class:`lcw.sim.VelocityJump`) the simulator applied.

    Attributes:
        index: its index in :attr:`lcw.sim.SimulationOptions.jumps`; step: the step it acted in.
        t: when (s, from the start of the run); q: the configuration then (rad);
        dq_before, dq_after: the velocity just before and just after it (rad/s).
        window: how long it acted (s): 0 for lcw's instantaneous jump; an engine that applies the jump's
            impulse as a force (:mod:`lcw.engines.mujoco_pushes`) gives its window, ``dq_after`` at its end.
        ground_impulse: over the window, the ground's impulse on the feet (N s, (x, y); the stance foot's
            alone in single support) that the engine measured; None for an instantaneous jump.
    """

    index: int
    step: int
    t: float
    q: np.ndarray
    dq_before: np.ndarray
    dq_after: np.ndarray
    window: float = 0.0
    ground_impulse: np.ndarray | None = None


@dataclass
class Trajectory:
    """The sampled run; row i is at time t[i]. Physical leg A is the stance leg on even steps.

    Attributes: t (s), q (rad), dq (rad/s), u (N m), force (F_x, F_y on the stance foot, N),
    step (index of the step), stance_foot_x (world x of the stance foot, m), retraction (the (stance, swing)
    telescopes' retraction, m, shape (n, 2), from an engine that moves them; None: the rigid legs of lcw's
    simulator, whose swing foot clears the ground by assumption), stance_foot_y (world height of the stance
    foot, m; None: 0 throughout).
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    u: np.ndarray
    force: np.ndarray
    step: np.ndarray
    stance_foot_x: np.ndarray
    retraction: np.ndarray | None = None
    stance_foot_y: np.ndarray | None = None

    @property
    def stance_foot_heights(self) -> np.ndarray:
        """:attr:`stance_foot_y`, zeros when it is None (m)."""
        return (
            np.zeros(len(self.t))
            if self.stance_foot_y is None
            else np.asarray(self.stance_foot_y, dtype=float)
        )

    def torso_advance(self, rotation: float) -> np.ndarray:
        """How far the torso state (q3, dq3) moves from the first sample while the stance leg turns by
        ``rotation`` (rad) (rad, rad/s), for a trajectory of one step whose stance angle q1 increases (an
        orbit's cycle from its post-impact state): linear in q1 between the samples, zero for a rotation
        <= 0 or fewer than two samples, the last sample's for a rotation beyond it."""
        if rotation <= 0.0 or len(self.t) < 2:
            return np.zeros(2)
        stance = self.q[:, 0]
        at = stance[0] + rotation
        q3, dq3 = np.interp(at, stance, self.q[:, 2]), np.interp(at, stance, self.dq[:, 2])
        return np.array([q3 - self.q[0, 2], dq3 - self.dq[0, 2]])


@dataclass
class SimulationResult:
    """Outcome of :func:`simulate`.

    ``status`` is "walking" when all requested steps were taken, else one of "fell", "no_impact",
    "lifted_off", "slipped", "no_liftoff", "off_ground", "tripped", "diverged"; ``message`` says what
    happened, with numbers. ``stats``: "scipy_segments", "compiled_segments" (segments integrated by each
    path), "rhs_evaluations" and "integration_steps" (right-hand side evaluations and accepted steps of both).
    ``jumps``: the velocity jumps applied, in order (a jump whose step ended before its time is not there).
    ``engine``: the engine that simulated the run ("lcw": this simulator; "mujoco": :mod:`lcw.engines`).
    ``contacts``: per step, what an engine with compliant contacts measured (objects with ``to_json()``,
    e.g. :class:`lcw.engines.ContactRecord`); empty for the rigid engine.
    """

    status: str
    message: str
    steps: list[StepRecord]
    trajectory: Trajectory
    impacts: list[ImpactResult] = field(default_factory=list)
    stats: dict[str, int] = field(default_factory=dict)
    jumps: list[JumpRecord] = field(default_factory=list)
    engine: str = "lcw"
    contacts: list = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True if the walker took every requested step."""
        return self.status == "walking"

    @property
    def distance(self) -> float:
        """Distance walked (m): world x of the last landing foot minus the first stance foot."""
        if not self.steps:
            return 0.0
        return self.steps[-1].stance_foot_x + self.steps[-1].step_length - self.steps[0].stance_foot_x

    @property
    def duration(self) -> float:
        """Simulated time (s) up to the last impact."""
        return sum(s.duration for s in self.steps)

    @property
    def average_speed(self) -> float:
        """Distance / simulated time (m/s) over the completed steps."""
        return self.distance / self.duration if self.steps else 0.0


class Recorder:
    """The sampled trajectory, kept as one chunk of rows per segment."""

    def __init__(self) -> None:
        self.chunks: list[tuple[np.ndarray, ...]] = []
        self._last: tuple[int, float] = (-1, -math.inf)

    def extend(
        self,
        t: np.ndarray,
        x: np.ndarray,
        u: np.ndarray,
        f: np.ndarray,
        step: int,
        xf: float,
        yf: float = 0.0,
    ) -> None:
        """Rows at the times t (n,) with states x (n, 6), torques u (n, 2), forces f (n, 2), the stance foot
        at world (xf, yf) (m)."""
        n = t.shape[0]
        if n:
            self.chunks.append(
                (
                    t,
                    x[:, :3],
                    x[:, 3:],
                    u,
                    f,
                    np.full(n, step, dtype=int),
                    np.full(n, float(xf)),
                    np.full(n, float(yf)),
                )
            )
            self._last = (step, float(t[-1]))

    def last_time(self, step: int) -> float:
        """Time of the last row of step ``step`` (-inf if it has none yet)."""
        return self._last[1] if self._last[0] == step else -math.inf

    def trajectory(self) -> Trajectory:
        if not self.chunks:
            return Trajectory(
                np.zeros(0),
                np.zeros((0, 3)),
                np.zeros((0, 3)),
                np.zeros((0, 2)),
                np.zeros((0, 2)),
                np.zeros(0, dtype=int),
                np.zeros(0),
                stance_foot_y=np.zeros(0),
            )
        cols = [np.concatenate([c[i] for c in self.chunks]) for i in range(8)]
        t, q, dq, u, f, step, xf, yf = (
            np.array(c, dtype=int if i == 5 else float) for i, c in enumerate(cols)
        )
        return Trajectory(t, q, dq, u, f, step, xf, stance_foot_y=yf)
