"""The metastability estimators against known answers: chains in closed form (two states, a chain whose
lambda_2 is known, a ladder), the fall that is not certain, and the Monte Carlo estimate of geometric walks
(its formula by hand, its interval against the chi-square one and its coverage)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.stats import chi2

from lcw.analysis.metastability import FallChain, PassageEstimate, first_passage
from lcw.errors import MetastabilityError


def chain_of(Q):
    """The full matrix of the transient block Q, the fall taking the rest of each row."""
    Q = np.asarray(Q, dtype=float)
    n = Q.shape[0]
    T = np.zeros((n + 1, n + 1))
    T[:n, :n] = Q
    T[:n, n] = 1.0 - Q.sum(axis=1)
    T[n, n] = 1.0
    return FallChain(T)


def test_one_state_is_the_geometric_walk():
    chain = chain_of([[0.99]])
    assert chain.lambda2 == pytest.approx(0.99)
    assert chain.mfpt == pytest.approx(100.0)
    assert chain.expected_steps(0) == pytest.approx(100.0)
    assert chain.fall_probability.tolist() == pytest.approx([0.01])


def test_two_states_in_closed_form():
    a, b, c, d = 0.6, 0.3, 0.2, 0.75
    chain = chain_of([[a, b], [c, d]])
    lam = 0.5 * (a + d) + math.sqrt((0.5 * (a - d)) ** 2 + b * c)
    assert chain.lambda2 == pytest.approx(lam, rel=1e-12)
    assert chain.mfpt == pytest.approx(1.0 / (1.0 - lam), rel=1e-10)
    det = (1 - a) * (1 - d) - b * c
    m = np.array([(1 - d) + b, (1 - a) + c]) / det
    np.testing.assert_allclose(chain.steps_to_fall, m, rtol=1e-12)
    assert chain.expected_steps([0.25, 0.75]) == pytest.approx(0.25 * m[0] + 0.75 * m[1], rel=1e-12)
    # the quasi-stationary distribution: pi_B / pi_A = (lambda - a) / c, and from it exactly 1 / (1 - lambda)
    pi = chain.quasi_stationary
    assert pi[1] / pi[0] == pytest.approx((lam - a) / c, rel=1e-10)
    assert chain.expected_steps(pi) == pytest.approx(1.0 / (1.0 - lam), rel=1e-10)


def test_a_chain_that_falls_alike_from_every_state():
    # Q = lam P, P row-stochastic: every step falls with probability 1 - lam wherever it starts, so
    # lambda_2 = lam and the MFPT is 1 / (1 - lam) from every start.
    rng = np.random.default_rng(3)
    P = rng.random((12, 12))
    P /= P.sum(axis=1, keepdims=True)
    lam = 0.97
    chain = chain_of(lam * P)
    assert chain.lambda2 == pytest.approx(lam, rel=1e-12)
    np.testing.assert_allclose(chain.steps_to_fall, 1.0 / (1.0 - lam), rtol=1e-10)
    start = rng.random(12)
    assert chain.expected_steps(start / start.sum()) == pytest.approx(1.0 / (1.0 - lam), rel=1e-10)


def test_a_ladder_by_back_substitution():
    # State i stays with s_i, climbs to i + 1 with u, falls otherwise; the top stays or falls. Q is upper
    # triangular, so lambda_2 = max s_i, and m_n = 1 / (1 - s_n), m_i = (1 + u m_(i+1)) / (1 - s_i).
    s = np.array([0.5, 0.8, 0.6, 0.85, 0.95])
    u = 0.1
    Q = np.diag(s) + np.diag(np.full(4, u), 1)
    chain = chain_of(Q)
    assert chain.lambda2 == pytest.approx(0.95, rel=1e-12)
    m = np.zeros(5)
    m[4] = 1.0 / (1.0 - s[4])
    for i in range(3, -1, -1):
        m[i] = (1.0 + u * m[i + 1]) / (1.0 - s[i])
    np.testing.assert_allclose(chain.steps_to_fall, m, rtol=1e-12)


def test_states_that_may_never_fall():
    # 0 -> 1 or the fall; 1 never leaves (it never falls); 2 falls or stays.
    chain = chain_of([[0.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.5]])
    assert chain.lambda2 == 1.0 and chain.mfpt == math.inf
    assert chain.steps_to_fall.tolist() == [math.inf, math.inf, 2.0]
    assert chain.expected_steps(2) == 2.0
    assert chain.expected_steps([0.5, 0.0, 0.5]) == math.inf


@pytest.mark.parametrize(
    "matrix, message",
    [
        ([[1.0]], "at least 2 states"),
        ([[0.5, 0.5, 0.0], [0.0, 1.0, 0.0]], "square"),
        ([[0.5, float("nan")], [0.0, 1.0]], "not finite"),
        ([[1.2, -0.2], [0.0, 1.0]], "outside"),
        ([[0.5, 0.4], [0.0, 1.0]], "row 0 .* sums to 0.9"),
        ([[0.5, 0.5], [0.5, 0.5]], "absorbing"),
        ("x", "array of numbers"),
    ],
)
def test_bad_matrices_are_refused(matrix, message):
    with pytest.raises(MetastabilityError, match=message):
        FallChain(matrix)


def test_bad_starts_are_refused():
    chain = chain_of([[0.5, 0.2], [0.1, 0.6]])
    for start, message in ((2, "not a transient state"), ([0.5, 0.6], "sums to"), ([1.0], "distribution")):
        with pytest.raises(MetastabilityError, match=message):
            chain.expected_steps(start)


def test_first_passage_by_hand():
    # 3 and 5 steps then a fall, 10 steps censored: S = 4 + 6 + 10 = 20 steps started, 2 falls.
    est = first_passage([3, 5, 10], [True, True, False])
    assert (est.walks, est.falls, est.steps, est.mfpt) == (3, 2, 20, 10.0)
    assert est.low < 10.0 < est.high


def test_the_interval_is_the_chi_square_one_for_a_rare_fall():
    est = first_passage([2000, 1500, 3000, 999, 2500], [True] * 5)
    F, S = 5, est.steps
    rate_low, rate_high = chi2.ppf(0.025, 2 * F) / (2 * S), chi2.ppf(0.975, 2 * F + 2) / (2 * S)
    assert est.low == pytest.approx(1.0 / rate_high, rel=2e-3)
    assert est.high == pytest.approx(1.0 / rate_low, rel=2e-3)


def test_no_fall_gives_a_lower_bound():
    est = first_passage([500] * 17, [False] * 17)
    S = 17 * 500
    assert est.mfpt == math.inf and est.high == math.inf
    assert est.low == pytest.approx(1.0 / (1.0 - 0.025 ** (1.0 / S)), rel=1e-12)
    assert est.low == pytest.approx(S / -math.log(0.025), rel=1e-3)


def test_every_walk_falling_at_once_gives_one_step():
    est = first_passage([0, 0, 0], [True, True, True])
    assert est.mfpt == 1.0 and est.low == 1.0 and est.high > 1.0


def test_the_interval_covers_the_truth_of_geometric_walks():
    # Geometric walks of per-step fall probability p, censored at their length: the 95 % interval holds
    # 1 / p in about 95 % of the repetitions (a little more: the exact interval is conservative).
    rng = np.random.default_rng(11)
    p, length, walks, repetitions = 0.02, 60, 20, 2000
    hits = 0
    for _ in range(repetitions):
        first = rng.geometric(p, walks)  # the step that falls, from 1
        fell = first <= length
        walked = np.where(fell, first - 1, length)
        est = first_passage(walked.tolist(), fell.tolist())
        hits += est.low <= 1.0 / p <= est.high
    assert 0.94 <= hits / repetitions <= 0.99


@pytest.mark.parametrize(
    "walked, fell, confidence, message",
    [
        ([], [], 0.95, "no walks"),
        ([3, -1], [True, False], 0.95, "integers >= 0"),
        ([3, 2.5], [True, False], 0.95, "integers >= 0"),
        ([3, True], [True, False], 0.95, "integers >= 0"),
        ([3, 4], [True], 0.95, "one entry per walk"),
        ([3, 4], [True, 1], 0.95, "booleans"),
        ([0, 0], [False, False], 0.95, "no step"),
        ([3, 4], [True, False], 1.0, "confidence"),
        ([3, 4], [True, False], 0.0, "confidence"),
    ],
)
def test_bad_walks_are_refused(walked, fell, confidence, message):
    with pytest.raises(MetastabilityError, match=message):
        first_passage(walked, fell, confidence)


def test_bad_totals_are_refused():
    with pytest.raises(MetastabilityError, match="falls"):
        PassageEstimate.of(5, 3, 5)
    with pytest.raises(MetastabilityError, match="falls"):
        PassageEstimate.of(4, 30, 3)
