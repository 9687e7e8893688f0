"""Metastability: how many steps a walker walks under a stochastic disturbance before it falls.

A walker disturbed at random on every step does not stay on its orbit, and sooner or later it falls. Its
**mean first passage time** (MFPT) is the expected number of steps up to the fall, the step that falls
included (Byl & Tedrake, "Metastable walking machines", IJRR 2009). A walker that falls with probability p
on every step, independently, has MFPT 1 / p. Two estimates, generic over the walker and the disturbance:

- from a Markov chain of the step-to-step state with an absorbing fall state (:class:`FallChain`, e.g. on a
  mesh of the post-impact section, :mod:`lcw.analysis.mesh`; Saglam & Byl, ICRA 2013): the expected steps
  to the fall from a start distribution, exact for the chain (:meth:`FallChain.expected_steps`, the
  solution of (I - Q) m = 1), and the estimate 1 / (1 - lambda_2) (:attr:`FallChain.mfpt`) from the
  chain's largest eigenvalue below the fall state's 1, which is the exact MFPT from the chain's
  quasi-stationary distribution, where a metastable walker spends its time before it falls;
- from walks (:func:`first_passage`): the steps each walk completed and whether it then fell (else it was
  censored, e.g. it walked its whole length), the maximum-likelihood MFPT of the geometric model with an
  exact confidence interval.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import ArrayLike

from lcw.errors import MetastabilityError

STOCHASTIC_TOL = 1e-9
"""How far a row of a transition matrix may sum from 1, and an entry lie below 0."""


# ---------------------------------------------------------------------------------------- the chain
class FallChain:
    """A Markov chain of n transient states and an absorbing fall state (the last one).

    Args:
        matrix: the (n + 1) x (n + 1) transition matrix, row-stochastic: ``matrix[i, j]`` is the probability
            that a step from state i ends in state j; state n is the fall, absorbing (its row is
            (0, ..., 0, 1)), n >= 1.

    Attributes:
        matrix: the transition matrix (a read-only copy).
        transient: Q, its n x n block between the transient states (sub-stochastic).
        fall_probability: the probability that one step from each transient state falls (n numbers).

    Raises :class:`lcw.errors.MetastabilityError` for a matrix that is not square, not finite, has
    entries outside [0, 1] or rows that do not sum to 1 (within :data:`STOCHASTIC_TOL`), or whose last state
    is not absorbing.
    """

    def __init__(self, matrix: ArrayLike) -> None:
        try:
            T = np.array(matrix, dtype=float)
        except (TypeError, ValueError):
            raise MetastabilityError("the transition matrix must be a square array of numbers") from None
        if T.ndim != 2 or T.shape[0] != T.shape[1] or T.shape[0] < 2:
            raise MetastabilityError(
                f"the transition matrix must be square with at least 2 states (one transient and the fall), "
                f"got shape {T.shape}"
            )
        if not np.all(np.isfinite(T)):
            raise MetastabilityError("the transition matrix has entries that are not finite")
        if T.min() < -STOCHASTIC_TOL or T.max() > 1.0 + STOCHASTIC_TOL:
            raise MetastabilityError(
                f"the transition matrix has entries outside [0, 1]: from {T.min():g} to {T.max():g}"
            )
        sums = T.sum(axis=1)
        bad = np.flatnonzero(np.abs(sums - 1.0) > STOCHASTIC_TOL)
        if bad.size:
            raise MetastabilityError(
                f"row {bad[0]} of the transition matrix sums to {sums[bad[0]]:.12g}, not 1 (rows are the "
                "states a step starts from)"
            )
        n = T.shape[0] - 1
        if abs(T[n, n] - 1.0) > STOCHASTIC_TOL:
            raise MetastabilityError(
                f"the last state (the fall) must be absorbing: its row stays there with probability "
                f"{T[n, n]:g}, not 1"
            )
        T = np.clip(T, 0.0, 1.0)
        T.flags.writeable = False
        self.matrix = T
        self.transient = T[:n, :n]
        self.fall_probability = T[:n, n]

    @property
    def size(self) -> int:
        """n, the number of transient states."""
        return self.transient.shape[0]

    @cached_property
    def lambda2(self) -> float:
        """lambda_2: the largest eigenvalue of the matrix below the fall state's 1, i.e. the spectral radius
        of Q (a non-negative matrix, so it is a real eigenvalue of Q, Perron-Frobenius), in [0, 1]."""
        lam = np.linalg.eigvals(self.transient)
        return float(min(1.0, np.abs(lam).max()))

    @property
    def mfpt(self) -> float:
        """The MFPT estimate 1 / (1 - lambda_2) (steps; inf when lambda_2 = 1: some states never fall)."""
        gap = 1.0 - self.lambda2
        return 1.0 / gap if gap > 0.0 else math.inf

    @cached_property
    def quasi_stationary(self) -> np.ndarray:
        """A quasi-stationary distribution: the left eigenvector of Q for lambda_2, normalized to sum 1 (the
        distribution of the state given that the walker has not fallen yet, after long walks). From it the
        expected steps to the fall are exactly 1 / (1 - lambda_2)."""
        lam, vectors = np.linalg.eig(self.transient.T)
        i = int(np.argmax(np.where(np.abs(np.abs(lam) - self.lambda2) <= 1e-9, lam.real, -np.inf)))
        v = np.abs(vectors[:, i].real)
        return v / v.sum()

    @cached_property
    def steps_to_fall(self) -> np.ndarray:
        """m: the expected steps to the fall from each transient state, the falling step included, exact for
        the chain: the solution of (I - Q) m = 1 on the states from which the fall is certain, inf on the
        others (those from which the chain can reach states that never fall)."""
        Q = self.transient
        edges = Q > 0.0
        reaches_fall = self._reaching(edges, self.fall_probability > 0.0)
        never = ~reaches_fall
        uncertain = self._reaching(edges, never)
        certain = ~uncertain
        m = np.full(self.size, math.inf)
        if certain.any():
            sub = Q[np.ix_(certain, certain)]
            m[certain] = np.linalg.solve(np.eye(sub.shape[0]) - sub, np.ones(sub.shape[0]))
        return m

    @staticmethod
    def _reaching(edges: np.ndarray, targets: np.ndarray) -> np.ndarray:
        """The states from which a path of ``edges`` (edges[i, j]: i -> j) leads into ``targets``."""
        reached = targets.copy()
        while True:
            grown = reached | (edges.astype(np.int64) @ reached.astype(np.int64) > 0)
            if np.array_equal(grown, reached):
                return reached
            reached = grown

    def expected_steps(self, start: int | ArrayLike) -> float:
        """The expected steps to the fall (the MFPT, exact for the chain) from ``start``: a transient state's
        index, or a distribution over the n transient states (non-negative, summing to 1)."""
        m = self.steps_to_fall
        if isinstance(start, (int, np.integer)) and not isinstance(start, bool):
            if not 0 <= start < self.size:
                raise MetastabilityError(
                    f"start state {start} is not a transient state (0 to {self.size - 1})"
                )
            return float(m[start])
        p = np.asarray(start, dtype=float)
        if p.shape != (self.size,) or not np.all(np.isfinite(p)) or p.min() < 0.0:
            raise MetastabilityError(
                f"start must be a state index or a distribution over the {self.size} transient states, "
                f"got shape {p.shape}"
            )
        if abs(p.sum() - 1.0) > STOCHASTIC_TOL:
            raise MetastabilityError(f"the start distribution sums to {p.sum():.12g}, not 1")
        if np.any((p > 0.0) & np.isinf(m)):
            return math.inf
        return float(p[p > 0.0] @ m[p > 0.0])

    def as_dict(self) -> dict:
        """JSON-ready: the states, lambda_2 and the MFPT estimate (the matrix is left out)."""
        return {"transient_states": self.size, "lambda2": self.lambda2, "mfpt_lambda2": self.mfpt}


# ---------------------------------------------------------------------------------------- the walks
@dataclass(frozen=True)
class PassageEstimate:
    """The MFPT from walks (:func:`first_passage`).

    Attributes:
        walks: the walks; falls: how many of them fell.
        steps: S, the steps the walks started, the falling ones included (the exposure).
        mfpt: the maximum-likelihood MFPT S / F (steps; inf without a fall).
        low, high: its confidence interval (steps; ``high`` is inf without a fall).
        confidence: the level of the interval, in (0, 1).
    """

    walks: int
    falls: int
    steps: int
    mfpt: float
    low: float
    high: float
    confidence: float

    @classmethod
    def of(cls, falls: int, steps: int, walks: int, confidence: float = 0.95) -> PassageEstimate:
        """The estimate from the totals: ``falls`` falls in ``steps`` steps started (module doc,
        :func:`first_passage`)."""
        if not (0.0 < confidence < 1.0):
            raise MetastabilityError(f"confidence must be in (0, 1), got {confidence}")
        if not (0 <= falls <= steps and falls <= walks) or steps < 1:
            raise MetastabilityError(
                f"{falls} falls in {walks} walks of {steps} steps in all: need 0 <= falls <= walks and "
                "at least one step"
            )
        from scipy.stats import beta  # here: scipy.stats is slow to import

        a = 1.0 - confidence
        p_low = 0.0 if falls == 0 else float(beta.ppf(a / 2.0, falls, steps - falls + 1))
        p_high = 1.0 if falls == steps else float(beta.ppf(1.0 - a / 2.0, falls + 1, steps - falls))
        return cls(
            walks=walks,
            falls=falls,
            steps=steps,
            mfpt=steps / falls if falls else math.inf,
            low=1.0 / p_high,
            high=1.0 / p_low if p_low > 0.0 else math.inf,
            confidence=confidence,
        )

    def as_dict(self) -> dict:
        """JSON-ready (inf becomes null in :func:`lcw.cli.write_json`)."""
        return {
            "walks": self.walks,
            "falls": self.falls,
            "steps": self.steps,
            "mfpt": self.mfpt,
            "low": self.low,
            "high": self.high,
            "confidence": self.confidence,
        }

    def describe(self) -> str:
        """E.g. "MFPT 2.1e+03 steps (95 % interval 8.6e+02 to 6.9e+03; 4 falls in 8401 steps)"."""
        high = "inf" if math.isinf(self.high) else f"{self.high:.3g}"
        head = f"MFPT {self.mfpt:.3g} steps" if self.falls else "MFPT beyond the walks (no fall)"
        return (
            f"{head} ({100 * self.confidence:g} % interval {self.low:.3g} to {high}; {self.falls} falls in "
            f"{self.steps} steps of {self.walks} walks)"
        )


def _integers(values: Sequence[int] | np.ndarray, name: str) -> np.ndarray:
    items = list(values)
    if not items:
        raise MetastabilityError(f"{name}: no walks given")
    out = []
    for v in items:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) or v < 0:
            raise MetastabilityError(f"{name} must be integers >= 0 (steps), got {v!r}")
        out.append(int(v))
    return np.array(out, dtype=np.int64)


def first_passage(
    walked: Sequence[int] | np.ndarray, fell: Sequence[bool] | np.ndarray, confidence: float = 0.95
) -> PassageEstimate:
    """The maximum-likelihood MFPT of walks, with its exact confidence interval.

    Walk i completed ``walked[i]`` steps; ``fell[i]`` says whether it then fell (in its step
    ``walked[i] + 1``) or was censored there (it walked its whole length, or was stopped for another
    reason). The geometric model, a fall with probability p in every step independently, gives the
    likelihood ``(1 - p)^(S - F) p^F`` with F the falls and S = sum(walked) + F the steps started, so the
    maximum-likelihood estimate is p = F / S and MFPT = 1 / p = S / F (inf without a fall). The interval is
    the exact (Clopper-Pearson) one of p, ``p_low = B^-1(a/2; F, S - F + 1)`` and
    ``p_high = B^-1(1 - a/2; F + 1, S - F)`` (B^-1 the beta distribution's quantile, a = 1 - confidence),
    turned into MFPT in [1 / p_high, 1 / p_low]; for a small p it is the chi-square (Poisson) interval of
    the fall rate, ``chi2^-1(a/2; 2F) / (2S)`` to ``chi2^-1(1 - a/2; 2F + 2) / (2S)``. Without a fall the
    interval's upper end is inf and its lower end 1 / (1 - (a/2)^(1/S)), about S / 3.7 at 95 %.

    Raises :class:`lcw.errors.MetastabilityError` for no walks, step counts that are not integers >= 0,
    flags that are not booleans, lists of different lengths, walks without a single step started or a
    confidence outside (0, 1).
    """
    steps = _integers(walked, "walked")
    flags = list(fell)
    if len(flags) != steps.size:
        raise MetastabilityError(
            f"walked and fell must have one entry per walk, got {steps.size} and {len(flags)}"
        )
    if not all(isinstance(f, (bool, np.bool_)) for f in flags):
        bad = next(f for f in flags if not isinstance(f, (bool, np.bool_)))
        raise MetastabilityError(f"fell must be booleans (True: the walk fell), got {bad!r}")
    falls = int(sum(bool(f) for f in flags))
    started = int(steps.sum()) + falls
    if started < 1:
        raise MetastabilityError("the walks started no step: nothing to estimate")
    return PassageEstimate.of(falls, started, int(steps.size), confidence)


__all__ = ["STOCHASTIC_TOL", "FallChain", "PassageEstimate", "first_passage"]
