"""What the hip motors do while MuJoCo's impact lasts.

lcw's rigid model makes the impact instantaneous: the controller's plan ends at the pre-impact state and the
next one starts at the post-impact state of eq. (7) and the relabeling of eq. (8). On MuJoCo the landing
foot sinks into a compliant ground for 10-50 ms (``solref``); the engine calls ``start_step`` only once the
foot has stopped (:mod:`lcw.engines.mujoco_engine`). An :class:`ImpactLaw` sets the hip torques in between:

- :class:`HeldTorques` holds the last torques of the step that ended. Over a 40 ms impact the held torques
  and the soft contact leave the torso 0.5-2 rad/s off the rigid post-impact rate; the RHC's torso (step-map
  eigenvalue 7.2) does not recover from that within the torque bound.
- :class:`TorsoServo` servos the torso and the new swing leg to the state the rigid impact map predicts. At
  the touchdown it applies lcw's impact map (:meth:`lcw.model.Walker.impact`, the controller's rigid model)
  to the measured pre-impact state; during the impact it computes the torques with which the rigid model
  (new stance foot pinned) gives the swing leg and the torso the accelerations of a PD law towards that
  post-impact state, moving on from it at the post-impact rates. The landing foot carries the torques into
  the ground, so the torso is actuated as long as the foot holds. Its ``phase`` says what the reference
  moves with: ``"time"`` (the default) with the time since the touchdown; ``"stance"`` with the stance leg,
  as far as it has turned since the touchdown at the post-impact stance rate, at the rates scaled by the
  stance leg's own (the torso waits while the landing leg does: on MuJoCo's 40 ms impact the stance leg
  turns about 0.02 rad, where the rigid map's stance rate would turn it 0.035 rad). A hard landing (a foot
  that comes down a step in the ground, 1 m/s where a level step lands at 0.2-0.4 m/s) asks for more than the
  motors' bound. :attr:`TorsoServo.saturation` says what the servo does then: ``"clip"`` (the default)
  leaves the engine to clip each of the law's torques to the bound, which spends it on the swing leg and
  leaves the torso, the RHC's unstable mode, to the impact; ``"scale"`` scales both torques alike into the
  bound (the law's torque in the same direction); ``"weighted"`` takes the bounded torques whose
  accelerations come closest to the law's, the torso's first (:attr:`TorsoServo.swing_weight`).

Each law is frozen settings; :meth:`ImpactLaw.begin` makes the :class:`ImpactPhase` of one impact.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from lcw.errors import EngineError
from lcw.model.impact import ImpactResult
from lcw.model.walker import Walker

PHASES = ("stance", "time")
"""Values of :attr:`TorsoServo.phase`."""
SATURATIONS = ("clip", "scale", "weighted")
"""Values of :attr:`TorsoServo.saturation`."""


class ImpactPhase(Protocol):
    """The hip torques of one impact in progress.

    Attributes:
        min_duration: the impact lasts at least this long after the touchdown (s), even once the landing
            foot has stopped.
    """

    min_duration: float

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u = (u1, u2) in N m at time t (s) and the measured state (q, dq), relabeled (the landing leg in
        stance)."""


class ImpactLaw(Protocol):
    """Makes the :class:`ImpactPhase` of each impact."""

    def begin(
        self,
        model: Walker,
        t: float,
        q_pre: np.ndarray,
        dq_pre: np.ndarray,
        u_last: np.ndarray,
        bound: float = math.inf,
    ) -> ImpactPhase:
        """The phase of the impact whose touchdown is at t (s): ``q_pre, dq_pre`` the last measured state
        before it (old labels, rad and rad/s), ``u_last`` the torques then (N m), ``model`` the controller's
        rigid model, ``bound`` the motors' bound on each |u| (N m)."""


class _Held:
    min_duration = 0.0

    def __init__(self, u: np.ndarray) -> None:
        self.u = np.asarray(u, dtype=float).copy()

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        return self.u


@dataclass(frozen=True)
class HeldTorques:
    """Hold the last torques of the step through the impact (module doc)."""

    def begin(
        self,
        model: Walker,
        t: float,
        q_pre: np.ndarray,
        dq_pre: np.ndarray,
        u_last: np.ndarray,
        bound: float = math.inf,
    ) -> ImpactPhase:
        """The phase that returns ``u_last`` (N m; the engine clamps it to ``bound``)."""
        return _Held(u_last)


@dataclass(frozen=True)
class TorsoServo:
    """Servo the torso and the new swing leg to the rigid impact map's post-impact state (module doc).

    Attributes:
        natural_frequency: of the PD law on the swing leg's and the torso's absolute angles (rad/s), in
            (0, 1000]. The impact lasts 2-3 contact time constants; 40-60 rad/s reaches the post-impact rates
            within MuJoCo's default 20 ms contact. The engine clamps the torques to the motors' bound.
        damping_ratio: of that law, > 0.
        min_duration: the impact phase lasts at least this long (s), >= 0: on a stiff contact the landing
            foot stops within a few ms, before the servo has converged.
        phase: what the reference moves with from the post-impact state (module doc): ``"stance"``, the
            stance leg's turn since the touchdown (angles q+ + dq+ s with s = max(0, q1 - q1+) / dq1+ in s,
            rates dq+ max(0, dq1) / dq1+; by time when dq1+ <= 0), or ``"time"``, the time since the
            touchdown (q+ + dq+ (t - t0), rates dq+).
        saturation: what the servo does when the law's torques exceed the motors' bound (module doc):
            ``"clip"``, the law's torques as they are, each clipped to the bound by the engine; ``"scale"``,
            both scaled by the same factor into the bound; ``"weighted"``, the bounded torques closest to the
            law (:func:`bounded_torques`, weighted by ``swing_weight``).
        swing_weight: with ``saturation="weighted"``, the weight of the swing leg's acceleration error
            against the torso's (1), in (0, 1]: 1 weighs both alike, 0.1 holds the torso first.
    """

    natural_frequency: float = 50.0
    damping_ratio: float = 1.0
    min_duration: float = 0.03
    phase: str = "time"
    saturation: str = "clip"
    swing_weight: float = 0.1

    def __post_init__(self) -> None:
        checks = {
            "natural_frequency": (0.0, 1000.0, "rad/s"),
            "damping_ratio": (0.0, 100.0, ""),
            "min_duration": (-1.0, 1.0, "s"),
            "swing_weight": (0.0, 1.0, ""),
        }
        for name, (lo, hi, unit) in checks.items():
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and math.isfinite(value) and lo < value <= hi
            if name == "min_duration":
                ok = ok and value >= 0.0
            if not ok:
                low = "[0" if name == "min_duration" else f"({lo:g}"
                unit = f" {unit}" if unit else ""
                raise EngineError(f"TorsoServo.{name} must be in {low}, {hi:g}]{unit}, got {value!r}{unit}")
        if self.phase not in PHASES:
            raise EngineError(f"TorsoServo.phase must be one of {', '.join(PHASES)}, got {self.phase!r}")
        if self.saturation not in SATURATIONS:
            raise EngineError(
                f"TorsoServo.saturation must be one of {', '.join(SATURATIONS)}, got {self.saturation!r}"
            )

    def begin(
        self,
        model: Walker,
        t: float,
        q_pre: np.ndarray,
        dq_pre: np.ndarray,
        u_last: np.ndarray,
        bound: float = math.inf,
    ) -> ImpactPhase:
        """The servo towards ``model.impact(q_pre, dq_pre)``'s post-impact state, within ``bound`` (N m)."""
        if not (isinstance(bound, (int, float)) and bound > 0.0):
            raise EngineError(f"the motors' bound must be a positive number of N m, got {bound!r}")
        return _Servo(self, model, t, model.impact(q_pre, dq_pre), float(bound))


def bounded_torques(A: np.ndarray, c: np.ndarray, weights: np.ndarray, bound: float) -> np.ndarray:
    """The torques u (N m), |u_i| <= ``bound``, that minimize ``sum_i weights_i (A u - c)_i^2``: A (2, 2)
    maps u to accelerations, c (2,) the accelerations asked for, weights (2,) > 0. Exact: the unconstrained
    minimizer when it is within the bound, else the best of the minimizers along the four edges of the
    box (the problem is convex, so its minimizer outside the box's interior lies on an edge)."""
    H = A.T @ (weights[:, None] * A)
    g = A.T @ (weights * c)
    u = np.linalg.solve(H, g)
    if np.all(np.abs(u) <= bound):
        return u
    best, best_u = math.inf, u
    for fixed in (0, 1):
        free = 1 - fixed
        for side in (-bound, bound):
            v = np.empty(2)
            v[fixed] = side
            v[free] = min(bound, max(-bound, (g[free] - H[free, fixed] * side) / H[free, free]))
            r = A @ v - c
            cost = float(r @ (weights * r))
            if cost < best:
                best, best_u = cost, v
    return best_u


class _Servo:
    def __init__(self, law: TorsoServo, model: Walker, t: float, rigid: ImpactResult, bound: float) -> None:
        w = law.natural_frequency
        self.kp, self.kd, self.min_duration = w * w, 2.0 * law.damping_ratio * w, law.min_duration
        self.bound, self.saturation = bound, law.saturation
        self.weights = np.array([law.swing_weight, 1.0])
        self.model, self.t0 = model, t
        self.q_plus, self.dq_plus = rigid.q_plus.copy(), rigid.dq_plus.copy()
        self.stance = law.phase == "stance" and self.dq_plus[0] > 0  # (else the stance leg does not advance)

    def torque(self, t: float, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """u with which eq. (1) gives (ddq2, ddq3) = -kp (q - q_ref) - kd (dq - dq_ref) in rows 2, 3, the
        reference moving on from the post-impact state with the law's phase (:attr:`TorsoServo.phase`);
        beyond the bound, as :attr:`TorsoServo.saturation` says."""
        m = self.model
        if self.stance:
            rate = self.dq_plus[0]
            s, scale = max(0.0, (q[0] - self.q_plus[0]) / rate), max(0.0, dq[0]) / rate
        else:
            s, scale = t - self.t0, 1.0
        q_ref = self.q_plus + self.dq_plus * s
        a = -self.kp * (q - q_ref) - self.kd * (dq - scale * self.dq_plus)
        # ddq = M^-1 (S u - h): rows 2 and 3 are A u - b
        Minv = np.linalg.inv(m.mass_matrix(q))
        A = (Minv @ m.input_matrix())[1:]
        b = (Minv @ m.bias(q, dq))[1:]
        if self.saturation == "weighted":
            return bounded_torques(A, a[1:] + b, self.weights, self.bound)
        u = np.linalg.solve(A, a[1:] + b)
        peak = float(np.max(np.abs(u)))
        if self.saturation == "scale" and peak > self.bound:
            return u * (self.bound / peak)
        return u


IMPACT_LAWS: dict[str, type] = {"servo": TorsoServo, "hold": HeldTorques}
"""lcw's impact laws by their short names (``--engine-set impact_law=hold``, ``sim_to_sim.py --impact``)."""

__all__ = ["IMPACT_LAWS", "HeldTorques", "ImpactLaw", "ImpactPhase", "TorsoServo", "bounded_torques"]
