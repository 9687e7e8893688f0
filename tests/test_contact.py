"""The contact-feasible torque (lcw.kernels.contact): the nearest torque of the polygon of the torque box and
the stance contact's rows, against SciPy's LP and SLSQP on the same polygon."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linprog

from lcw.kernels.contact import feasible_torque
from lcw.rhc.qp import LeastSquaresQP


def _rows(uc, fc, A, u_max, f_min, mu):
    """The contact's rows ``B u <= c`` (f_min - F_y, F_x - mu F_y, -F_x - mu F_y), unit-normalized."""
    B = np.array([-A[1], A[0] - mu * A[1], -A[0] - mu * A[1]])
    at_uc = np.array([f_min - fc[1], fc[0] - mu * fc[1], -fc[0] - mu * fc[1]])
    c = B @ uc - at_uc
    n = np.linalg.norm(B, axis=1)
    return B / n[:, None], c / n


def _reference(uc, fc, A, u_max, f_min, mu):
    """(worst contact row at the optimum, torque): the least worst row over the box (SciPy's HiGHS LP in
    (u, t)), then the torque nearest u_c within the box and the rows relaxed by it (ProxQP, polished to the
    KKT point, :class:`lcw.rhc.qp.LeastSquaresQP`)."""
    B, c = _rows(uc, fc, A, u_max, f_min, mu)
    lp = linprog(
        [0.0, 0.0, 1.0],
        A_ub=np.column_stack([B, -np.ones(3)]),
        b_ub=c,
        bounds=[(-u_max, u_max), (-u_max, u_max), (None, None)],
        method="highs",
    )
    assert lp.status == 0
    worst = lp.x[2]
    s = max(worst, 0.0) + 1e-9  # (relaxed a little: a single point is a hard feasible set for ProxQP)
    qp = LeastSquaresQP(2, 5)
    res = qp.solve(
        np.eye(2),
        uc,
        np.ones(2),
        0.0,
        np.vstack([np.eye(2), B]),
        np.array([-u_max, -u_max, -np.inf, -np.inf, -np.inf]),
        np.concatenate([[u_max, u_max], c + s]),
    )
    assert res.ok, res.status
    return worst, res.x


def _case(rng):
    u_max = 150.0
    mu = float(rng.uniform(0.3, 0.9))
    f_min = float(rng.uniform(0.0, 200.0))
    uc = rng.normal(0.0, 150.0, 2)
    fc = np.array([rng.normal(0.0, 200.0), rng.uniform(-100.0, 500.0)])
    A = rng.normal(0.0, 3.0, (2, 2))  # N / (N m): the reaction's change per hip torque
    return uc, fc, A, u_max, f_min, mu


def test_the_feasible_torque_is_the_polygons_nearest_point(rng):
    """On random polygons (the torque box and the contact's three rows at random reactions), the kernel's
    torque is the one SciPy finds: u_c where it is feasible, else the nearest point of the polygon, and on
    an empty polygon the nearest torque of the box among those whose worst contact row is least."""
    seen = {"inside": 0, "projected": 0, "empty": 0}
    for _ in range(400):
        uc, fc, A, u_max, f_min, mu = _case(rng)
        u = np.array(feasible_torque(*uc, *fc, *A.ravel(), u_max, f_min, mu))
        worst, u_ref = _reference(uc, fc, A, u_max, f_min, mu)
        B, c = _rows(uc, fc, A, u_max, f_min, mu)
        assert np.all(np.abs(u) <= u_max)  # the box is hard
        inside = np.all(np.abs(uc) <= u_max) and np.all(B @ uc <= c)
        if inside:
            assert np.array_equal(u, uc)
            seen["inside"] += 1
            continue
        if worst > 1e-9:
            # no torque of the box keeps the contact: the worst row is the least possible, and no torque of
            # the box at that violation is nearer u_c (to the relaxation, a few 1e-7 N m, that each solver
            # needs to see a feasible set that may be a single point)
            assert np.max(B @ u - c) == pytest.approx(worst, abs=1e-6)
            assert np.linalg.norm(u - uc) <= np.linalg.norm(u_ref - uc) + 1e-6
            seen["empty"] += 1
        else:
            np.testing.assert_allclose(u, u_ref, rtol=0, atol=1e-6)
            assert np.max(B @ u - c) <= 1e-6
            seen["projected"] += 1
    assert min(seen.values()) >= 40, seen  # every case was exercised


def test_on_the_torque_box_alone_it_is_the_saturation(rng):
    """Where the contact's rows hold everywhere near (a reaction that a torque does not change, well inside
    the cone), the nearest torque of the box is the actuators' saturation clip(u_c, -u_max, u_max)."""
    for _ in range(50):
        uc = rng.normal(0.0, 200.0, 2)
        u = feasible_torque(*uc, 10.0, 300.0, 0.0, 0.0, 0.0, 0.0, 150.0, 20.0, 0.75)
        assert u == tuple(np.clip(uc, -150.0, 150.0))


def test_the_feasible_torque_is_continuous_in_the_command(rng):
    """Along a line of commands that crosses the polygon, its edges and (often) its outside, the torque
    changes by no more than the command (a projection onto a convex set is 1-Lipschitz)."""
    for _ in range(20):
        _, f0, A, u_max, f_min, mu = _case(rng)  # one polygon: F = f0 + A u
        a, b = rng.normal(0.0, 200.0, 2), rng.normal(0.0, 200.0, 2)
        hs = np.linspace(0.0, 1.0, 401)
        us = []
        for h in hs:
            uc = a + h * (b - a)
            us.append(feasible_torque(*uc, *(f0 + A @ uc), *A.ravel(), u_max, f_min, mu))
        us = np.array(us)
        steps = np.linalg.norm(np.diff(us, axis=0), axis=1)
        worst = np.max(steps / (np.linalg.norm(b - a) * (hs[1] - hs[0])))
        assert worst <= 1.0 + 1e-6
