"""The ProxSuite QP of eq. (20): unconstrained least squares, active constraints, reuse, failures."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from lcw.errors import ControllerError
from lcw.rhc.qp import LeastSquaresQP, SoftRows


def _problem(rng, n=4, m=3, k=6, scale=True):
    A = rng.normal(size=(m, n))
    if scale:  # very different column scales, as the levers of early and late bumps
        A = A * np.array([1e-2, 1.0, 30.0, 0.3])[:n]
    b = rng.normal(size=m)
    w = rng.uniform(0.5, 2.0, m)
    reg = np.full(n, 1e-3)
    C = rng.normal(size=(k, n))
    return A, b, w, reg, C


def _objective(A, b, w, reg):
    return lambda x: float(np.sum(w * (A @ x - b) ** 2) + np.sum(reg * x**2))


def _active_set_optimum(A, b, w, reg, C, lo, up):
    """The exact optimum by enumerating active sets (each row inactive, at its lower or at its upper
    bound) and solving the KKT system of each; the feasible one of least objective."""
    n = A.shape[1]
    H = 2.0 * ((A * w[:, None]).T @ A + np.diag(reg))
    g = -2.0 * (A * w[:, None]).T @ b
    f = _objective(A, b, w, reg)
    best, best_f = None, np.inf
    for code in itertools.product((0, 1, 2), repeat=C.shape[0]):
        rows = [i for i, c in enumerate(code) if c]
        if len(rows) > n or any(code[i] == 1 and not np.isfinite(lo[i]) for i in rows):
            continue
        E = C[rows]
        e = np.array([lo[i] if code[i] == 1 else up[i] for i in rows])
        K = np.block([[H, E.T], [E, np.zeros((len(rows), len(rows)))]])
        try:
            sol = np.linalg.solve(K, np.concatenate([-g, e]))
        except np.linalg.LinAlgError:
            continue
        x = sol[:n]
        if np.all(C @ x <= up + 1e-9) and np.all(C @ x >= lo - 1e-9) and f(x) < best_f:
            best, best_f = x, f(x)
    return best


def test_unconstrained_solution_equals_least_squares(rng):
    qp = LeastSquaresQP(4, 6, eps_abs=1e-10)
    for _ in range(5):
        A, b, w, reg, C = _problem(rng)
        res = qp.solve(A, b, w, reg, C, -np.inf * np.ones(6), np.inf * np.ones(6))
        assert res.ok
        stacked = np.vstack([A * np.sqrt(w)[:, None], np.diag(np.sqrt(reg))])
        rhs = np.concatenate([b * np.sqrt(w), np.zeros(4)])
        x_ls = np.linalg.lstsq(stacked, rhs, rcond=None)[0]
        np.testing.assert_allclose(res.x, x_ls, rtol=1e-6, atol=1e-8)
        assert res.objective == pytest.approx(_objective(A, b, w, reg)(x_ls), rel=1e-9)
    assert qp.solves == 5 and qp.failures == 0


def test_active_constraints_are_respected_and_optimal(rng):
    qp = LeastSquaresQP(4, 6, eps_abs=1e-10)
    for _ in range(5):
        A, b, w, reg, C = _problem(rng)
        stacked = np.vstack([A * np.sqrt(w)[:, None], np.diag(np.sqrt(reg))])
        x_free = np.linalg.lstsq(stacked, np.concatenate([b * np.sqrt(w), np.zeros(4)]), rcond=None)[0]
        # bounds around a feasible point away from the unconstrained solution: some rows cut it off
        x_feasible = x_free + rng.normal(0.0, 0.5, 4)
        lo = C @ x_feasible - rng.uniform(0.0, 0.3, 6)
        up = C @ x_feasible + rng.uniform(0.0, 0.3, 6)
        lo[::2] = -np.inf
        assert np.any((C @ x_free > up) | (C @ x_free < lo))
        res = qp.solve(A, b, w, reg, C, lo, up)
        assert res.ok
        cx = C @ res.x
        assert np.all(cx <= up + 1e-7) and np.all(cx >= lo - 1e-7)
        assert res.max_violation < 1e-7
        f = _objective(A, b, w, reg)
        best = _active_set_optimum(A, b, w, reg, C, lo, up)
        assert res.objective == pytest.approx(f(best), rel=1e-6)
        np.testing.assert_allclose(res.x, best, rtol=1e-4, atol=1e-6)


def test_infeasible_problem_is_reported_not_raised(rng):
    qp = LeastSquaresQP(2, 2)
    A, b, w = np.eye(2), np.ones(2), np.ones(2)
    C = np.array([[1.0, 0.0], [1.0, 0.0]])  # x1 >= 1 and x1 <= -1
    res = qp.solve(A, b, w, 1e-6, C, np.array([1.0, -np.inf]), np.array([np.inf, -1.0]))
    assert not res.ok
    assert "SOLVED" not in res.status or res.status != "PROXQP_SOLVED"
    assert qp.failures == 1
    # the same object still solves a feasible problem afterwards
    res = qp.solve(A, b, w, 1e-6, C, np.array([-np.inf, -np.inf]), np.array([np.inf, np.inf]))
    assert res.ok
    np.testing.assert_allclose(res.x, np.ones(2), atol=1e-5)


def test_soft_rows_give_the_least_violating_solution(rng):
    qp = LeastSquaresQP(2, 2, soft=SoftRows(quadratic=1e4))
    A, b, w = np.eye(2), np.ones(2), np.ones(2)
    C = np.array([[1.0, 0.0], [1.0, 0.0]])
    res = qp.solve(
        A, b, w, 1e-6, C, np.array([1.0, -np.inf]), np.array([np.inf, -1.0]), soft=np.array([True, True])
    )
    assert res.ok
    assert res.slack > 0.9  # the two rows are 2 apart: each is violated by about 1
    assert abs(res.x[0]) < 0.1


@pytest.mark.parametrize(("linear", "slack"), [(1.0, 0.5), (1.5, 0.25), (2.5, 0.0), (10.0, 0.0)])
def test_linear_penalty_is_exact_above_the_multiplier(linear, slack):
    """min (x0 - 1)^2 + (x1 - 1)^2 s.t. x0 <= 0 has the multiplier 2 on its row. Softened, the slack obeys
    2 (sigma - 1) + linear = 0: sigma = max(0, 1 - linear / 2), so the hard solution x0 = 0 is the soft
    one exactly when linear >= 2; a quadratic penalty alone moves it for any weight."""
    A, b, w, C = np.eye(2), np.ones(2), np.ones(2), np.array([[1.0, 0.0]])
    res = LeastSquaresQP(2, 1, soft=SoftRows(linear=linear)).solve(
        A, b, w, 0.0, C, np.array([-np.inf]), np.array([0.0]), soft=np.array([True])
    )
    assert res.ok
    assert res.slack == pytest.approx(slack, abs=1e-7)
    np.testing.assert_allclose(res.x, [slack, 1.0], atol=1e-7)
    quadratic = LeastSquaresQP(2, 1, soft=SoftRows(quadratic=1e6)).solve(
        A, b, w, 0.0, C, np.array([-np.inf]), np.array([0.0]), soft=np.array([True])
    )
    assert 0.0 < quadratic.x[0] < 1e-5  # 1 / (1 + 1e6): close, never exact


def _multipliers(A, b, w, reg, C, lo, up, x):
    """The multipliers of the unit-normalized rows at the optimum x (0 on the inactive rows), from the
    stationarity of the objective on the active rows."""
    grad = 2.0 * ((A * w[:, None]).T @ (A @ x - b) + reg * x)
    Cn = C / np.linalg.norm(C, axis=1)[:, None]
    active = np.flatnonzero((np.abs(C @ x - up) < 1e-7) | (np.abs(C @ x - lo) < 1e-7))
    z = np.zeros(C.shape[0])
    if active.size:
        z[active] = np.linalg.lstsq(Cn[active].T, -grad, rcond=None)[0]
    np.testing.assert_allclose(Cn.T @ z, -grad, atol=1e-6 * (1.0 + np.abs(grad).max()))
    return z


def _bounds_off_the_free_optimum(rng, A, b, w, reg, C):
    """Row bounds around a random feasible point away from the unconstrained optimum
    (some rows cut it off)."""
    n, k = A.shape[1], C.shape[0]
    stacked = np.vstack([A * np.sqrt(w)[:, None], np.diag(np.sqrt(reg))])
    x_free = np.linalg.lstsq(stacked, np.concatenate([b * np.sqrt(w), np.zeros(n)]), rcond=None)[0]
    x_feasible = x_free + rng.normal(0.0, 0.5, n)
    return C @ x_feasible - rng.uniform(0.0, 0.3, k), C @ x_feasible + rng.uniform(0.0, 0.3, k)


def test_soft_rows_are_exact_when_the_hard_problem_is_feasible(rng):
    """On random feasible problems, every row soft with a linear weight above the sum of the multipliers
    gives the hard optimum (found by enumerating active sets) with no slack; below it, the optimum moves
    off the rows and trades violation for objective."""
    n, k = 4, 6
    exact, below = 0, 0
    for _ in range(8):
        A, b, w, reg, C = _problem(rng)
        lo, up = _bounds_off_the_free_optimum(rng, A, b, w, reg, C)
        best = _active_set_optimum(A, b, w, reg, C, lo, up)
        total = float(np.sum(np.abs(_multipliers(A, b, w, reg, C, lo, up, best))))
        f = _objective(A, b, w, reg)
        soft = np.ones(k, bool)
        res = LeastSquaresQP(n, k, soft=SoftRows(linear=1.5 * total + 1e-6)).solve(
            A, b, w, reg, C, lo, up, soft=soft
        )
        assert res.ok
        assert res.slack < 1e-7 and res.max_violation < 1e-7
        np.testing.assert_allclose(res.x, best, rtol=1e-4, atol=1e-6)
        assert res.objective == pytest.approx(f(best), rel=1e-6)
        exact += 1
        if total > 1e-3:
            res = LeastSquaresQP(n, k, soft=SoftRows(linear=0.5 * total)).solve(
                A, b, w, reg, C, lo, up, soft=soft
            )
            assert res.ok
            assert res.slack > 1e-6 and res.max_violation > 1e-6
            assert res.objective < f(best)
            below += 1
    assert exact == 8 and below >= 4


def test_bad_arguments():
    with pytest.raises(ControllerError):
        LeastSquaresQP(0, 1)
    with pytest.raises(ControllerError, match="SoftRows.linear"):
        SoftRows()
    with pytest.raises(ControllerError, match="SoftRows.linear"):
        SoftRows(linear=-1.0, quadratic=1.0)
    with pytest.raises(ControllerError, match="polish_eps"):
        LeastSquaresQP(2, 1, polish_eps=0.0)
    with pytest.raises(ControllerError, match="eps_abs"):
        LeastSquaresQP(2, 1, eps_abs=float("nan"))
    qp = LeastSquaresQP(2, 1)
    with pytest.raises(ValueError, match="lower bound"):
        qp.solve(np.eye(2), np.ones(2), np.ones(2), 0.0, np.ones((1, 2)), np.array([1.0]), np.array([0.0]))


@pytest.mark.parametrize("conditioning", [1.0, 1e-5])
def test_polished_solution_is_the_exact_optimum(rng, conditioning):
    """Polishing returns the KKT point of the true active set: the enumerated optimum to rounding, also on
    an ill-conditioned Hessian (eigenvalues spread over 1e10, as with the 2-step horizon). A degenerate
    optimum (more rows at their bounds than unknowns) is left to ProxQP's tight solve."""
    n, k = 4, 6
    qp = LeastSquaresQP(n, k)
    f_opt = []
    for _ in range(8):
        A, b, w, reg, C = _problem(rng, n=n, k=k)
        A = A * np.array([1.0, conditioning, 1.0, conditioning])
        reg = np.full(n, 1e-10)
        lo, up = _bounds_off_the_free_optimum(rng, A, b, w, reg, C)
        best = _active_set_optimum(A, b, w, reg, C, lo, up)
        res = qp.solve(A, b, w, reg, C, lo, up)
        assert res.ok
        scale = 1 + np.abs(best).max()
        if res.polished:
            np.testing.assert_allclose(res.x, best, rtol=1e-8, atol=1e-9 * scale)
            assert res.max_violation <= 1e-9 * scale
            f_opt.append(res.objective == pytest.approx(_objective(A, b, w, reg)(best), rel=1e-10))
        else:  # ProxQP to eps_abs = 1e-9
            np.testing.assert_allclose(res.x, best, rtol=1e-4, atol=1e-5 * scale)
    assert qp.polished >= 6 and all(f_opt)


def test_a_wrong_active_set_guess_is_corrected_or_refused(rng):
    """kkt_point (the polishing) starts from any guess: from an empty guess with the optimum on two rows it
    adds them; it never returns a point that violates a row."""
    n, k = 4, 6
    qp = LeastSquaresQP(n, k)
    A, b, w, reg, C = _problem(rng, n=n, k=k)
    x_free = np.linalg.lstsq(A * np.sqrt(w)[:, None], b * np.sqrt(w), rcond=None)[0]
    lo = np.full(k, -np.inf)
    up = C @ x_free - 0.2  # every row cuts the unconstrained optimum off
    Aw = A * w[:, None]
    H = Aw.T @ A + np.diag(reg)
    g = Aw.T @ b
    x = qp.kkt_point(H, g, C, lo, up, x_free, np.zeros(k))
    best = _active_set_optimum(A, b, w, reg, C, lo, up)
    if x is not None:
        np.testing.assert_allclose(x, best, rtol=1e-8, atol=1e-9)
    assert x is None or np.all(C @ x <= up + 1e-9)
