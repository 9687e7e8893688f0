"""Where Gauss-Newton starts: the plan in force (warm start), and the first guesses for a step's first
decision when even that is predicted to fall.

- :func:`warm_start`: the plan in force expressed in the new decision's family (exactly: the family is time
  consistent); at a step's first decision, the next-step part of the last plan (2-step horizon) or P = 0.
- the first-guess strategies, a part of :class:`lcw.rhc.RHCSettings`: :class:`TorsoGuess` (the torso's
  deviation only, the default) and :class:`FullStateGuess` (the whole post-impact state);
- :class:`StartingPoint`: the sequence a decision runs before its own Gauss-Newton
  (:func:`lcw.rhc.decision.decide`): a start shifted for the estimated disturbance, continuation in the
  disturbance, the first guess, the 2-step horizon planned one step ahead first, and continuation in the
  torso state after a push. The guesses use the designed orbit's linearization
  (:class:`lcw.rhc.linearization.OrbitLinearization`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from lcw.planning.horizon import HorizonPrediction, HorizonPredictor
from lcw.planning.reference import Reference, ReferenceFamily
from lcw.rhc.linearization import OrbitLinearization
from lcw.rhc.problem import DecisionProblem
from lcw.rhc.records import Plan
from lcw.rhc.solver import Candidate, Iterates
from lcw.rhc.target import AimedOrbit


@dataclass(frozen=True)
class TorsoGuess:
    """First guess of a step's first decision when even the warm start is predicted to fall (no gradient to
    follow): the linearization of psi+ on the designed orbit in the torso's deviation S1 - S1^f."""


@dataclass(frozen=True)
class FullStateGuess:
    """First guess from the linearization of psi+ on the designed orbit in the deviation of the whole
    post-impact state, torso S1 *and* legs S2 (the start of the p = 0 reference), from the orbit's. After a
    step whose end was moved (a free step end, docs/disturbance-rejection.md) the legs start off the orbit,
    and the torso-only guess falls too. Acts only on fallen predictions (never on or near the orbit)."""


def warm_start(
    horizon: HorizonPredictor, family: ReferenceFamily, plan: Plan | None, base: Reference, first: bool
) -> np.ndarray:
    """P of the plan in force, expressed in the new decision's family (``base`` is its p = 0 member)."""
    P = np.zeros(horizon.dimension)
    if plan is None:
        return P
    if first:
        if horizon.steps == 2:  # the next-step part of the last plan becomes the present step's bumps
            _, p_next = horizon.split(plan.P)
            P[: len(p_next)] = p_next
        return P
    P[: horizon.n_now] = family.represent(plan.reference, base)
    P[horizon.n_now :] = horizon.split(plan.P)[1]
    return P


class StartingPoint:
    """The start of a decision's Gauss-Newton, and the first guesses (module doc).

    Args:
        linearization: the designed orbit's linearization.
        first_guess: :class:`TorsoGuess` or :class:`FullStateGuess`.
        shifted_start: the disturbance-shifted start of a step's first decision
            (:attr:`lcw.rhc.DisturbanceObserver.shifted_start`); with it the first guess includes delta.
        orbit_guess: ``(J_p, du, error) -> P``, the least-squares plan on the linearization.
        orbit: the orbit aimed at (:class:`lcw.rhc.target.AimedOrbit`); the guesses measure the deviation
            from it.
    """

    def __init__(
        self,
        linearization: OrbitLinearization,
        first_guess: TorsoGuess | FullStateGuess,
        shifted_start: bool,
        orbit_guess: Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray],
        orbit: AimedOrbit,
    ) -> None:
        self.linearization = linearization
        self.first_guess = first_guess
        self.shifted_start = shifted_start
        self.orbit_guess = orbit_guess
        self.orbit = orbit

    def _aim(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(S1^f, q+, dq+) of the orbit aimed at."""
        return self.orbit.target, self.orbit.q_plus, self.orbit.dq_plus

    def linear_guess(self, torso: np.ndarray, delta: float = 0.0) -> np.ndarray:
        """P of ``min ||J_p p + J_x (torso - S1^f) + J_delta delta||_Q^2 + torque-change penalty`` on the
        designed orbit (p_next = 0; delta = 0: no such term)."""
        J_p, J_x, du = self.linearization.torso()
        error = J_x @ (torso - self._aim()[0])
        if delta != 0.0:
            error = error + self.linearization.disturbance() * delta
        return self.orbit_guess(J_p, du, error)

    def state_guess(self, q: np.ndarray, dq: np.ndarray) -> np.ndarray:
        """P of ``min ||J_p p + J_s (S2 - S2*) + J_x (S1 - S1^f)||_Q^2 + torque-change penalty`` on the
        designed orbit, for the post-impact state (q, dq)."""
        J_p, J_s, J_x, du = self.linearization.full_state()
        target, q_plus, dq_plus = self._aim()
        ds = np.concatenate([q[:2] - q_plus[:2], dq[:2] - dq_plus[:2]])
        dx = np.array([q[2], dq[2]]) - target
        return self.orbit_guess(J_p, du, J_s @ ds + J_x @ dx)

    def shifted(self, problem: DecisionProblem, P: np.ndarray, cur: HorizonPrediction) -> Candidate:
        """The standing candidate with the smallest torso error among the warm start (P, cur) and P + s g,
        s = 1, 1/2, 1/4, with g the disturbance part of the linear guess (the designed orbit's plan shifted
        for delta); (P, cur) if none stands or delta = 0. Under a persistent disturbance (a slope,
        docs/disturbance-rejection.md) the periodic plan is not p = 0, and p = 0 may be predicted to fall."""
        delta = problem.disturbance
        if delta == 0.0:
            return P, cur
        candidates = [(P, cur)]
        guess = self.linear_guess(self._aim()[0], delta)
        for scale in (1.0, 0.5, 0.25):
            Pc = P + scale * guess
            pred = problem.predict(Pc)
            if not pred.fell:
                candidates.append((Pc, pred))
        return min(candidates, key=lambda c: problem.merit(c[1]))

    def continuation(
        self,
        problem: DecisionProblem,
        P: np.ndarray,
        solve: Callable[[DecisionProblem, Candidate, int], Iterates],
    ) -> tuple[np.ndarray, HorizonPrediction, int]:
        """Continuation in the disturbance when the starting plan is predicted to fall under delta (no
        gradient to follow): Gauss-Newton under the largest fraction of delta (of 1/2, 1/4, 1/8, 0) under
        which the plan stands, then under growing fractions up to delta, each from the previous plan.
        Returns (P, its prediction under delta, QP solves); if even the last plan falls under delta, the
        last plan that stands and its prediction under the fraction it stands under (the best the family
        can do: it is then planned against part of the estimated disturbance only)."""
        delta = problem.disturbance
        start = None
        for f in (0.5, 0.25, 0.125, 0.0):
            if not problem.with_disturbance(f * delta).predict(P).fell:
                start = f
                break
        iterations = 0
        standing = None  # the plan under the largest fraction of delta it stands under
        if start is not None:
            for f in [start] + [start + (1.0 - start) * k / 4 for k in (1, 2, 3)]:
                part = problem.with_disturbance(f * delta)
                cur = part.predict(P)
                if cur.fell:
                    break
                res = solve(part, (P, cur), problem.horizon.steps)
                P, cur = res.P, res.prediction
                iterations += res.iterations
                standing = (P, cur)
        full = problem.predict(P)
        if full.fell and standing is not None:
            return standing[0], standing[1], iterations
        return P, full, iterations

    @staticmethod
    def torso_continuation(
        problem: DecisionProblem,
        P: np.ndarray,
        anchor: np.ndarray,
        solve: Callable[[DecisionProblem, Candidate, int], Iterates],
    ) -> tuple[np.ndarray, HorizonPrediction, int]:
        """Continuation in the torso state when a mid-step warm start is predicted to fall from it (a push
        since the last decision; no gradient to follow): Gauss-Newton from the torso state ``anchor`` the plan
        in force predicted for now, moved towards the planning one by quarters of the way, each from the
        previous plan; a part-way state from which the plan falls is approached by halves of the stride, down
        to 1/64 of the way. Returns (P, its prediction from the planning state, QP solves); if that falls,
        the last plan that stands and its prediction from the state it stands from."""
        iterations, standing = 0, None
        done, stride = 0.0, 0.25
        while done < 1.0 and stride >= 1.0 / 64:
            f = min(1.0, done + stride)
            part = dataclasses.replace(problem, torso=anchor + f * (problem.torso - anchor))
            cur = part.predict(P)
            if cur.fell:
                stride *= 0.5
                continue
            res = solve(part, (P, cur), problem.horizon.steps)
            P, iterations, standing = res.P, iterations + res.iterations, (res.P, res.prediction)
            done = f
        full = problem.predict(P)
        if full.fell and standing is not None:
            return standing[0], standing[1], iterations
        return P, full, iterations

    def start(
        self,
        problem: DecisionProblem,
        P: np.ndarray,
        cur: HorizonPrediction,
        q: np.ndarray,
        dq: np.ndarray,
        solve: Callable[[DecisionProblem, Candidate, int], Iterates],
        anchor: np.ndarray | None = None,
    ) -> tuple[np.ndarray, HorizonPrediction, int]:
        """The start of the decision's Gauss-Newton from the warm start (P, cur) at the planning state
        (q, dq); ``solve(problem, (P, cur), steps)`` runs Gauss-Newton; ``anchor``: the torso state the plan
        in force predicted for a mid-step decision (:meth:`torso_continuation`). Returns (P, prediction, QP
        solves)."""
        iterations = 0
        delta = problem.disturbance
        if problem.first and self.shifted_start:
            P, cur = self.shifted(problem, P, cur)
        if cur.fell and delta != 0.0:
            P, cur, iterations = self.continuation(problem, P, solve)
        if cur.fell and problem.first:
            # Even the first guess falls (no gradient to follow): start from the linearization of psi+ on
            # the designed orbit (with the shifted start including delta), scaled down until it stands.
            if isinstance(self.first_guess, FullStateGuess):
                guess = self.state_guess(q, dq)
            else:
                guess = self.linear_guess(problem.torso, delta if self.shifted_start else 0.0)
            for scale in (1.0, 0.5, 0.25, 0.125):
                trial = problem.predict(scale * guess, steps=1)
                if not trial.fell:
                    P = scale * guess
                    cur = problem.predict(P)
                    break
        if cur.fell and problem.horizon.steps == 2:
            # The uncorrected next step falls: plan one step ahead first (end parameters frozen), then
            # look two steps ahead from there.
            one = problem.predict(P, steps=1)
            res = solve(problem, (P, one), 1)
            P = res.P
            iterations += res.iterations
            cur = problem.predict(P)
        if cur.fell and anchor is not None and not problem.first:
            P, cur, more = self.torso_continuation(problem, P, anchor, solve)
            iterations += more
        return P, cur, iterations
