"""Single-support inverse dynamics with derivatives: against the Walker's own API and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from lcw.model.dynamics import StanceDynamics


def _random_state(rng):
    q = rng.uniform(-0.6, 0.6, 3)
    dq = rng.uniform(-2.0, 2.0, 3)
    ddq = rng.uniform(-10.0, 10.0, 3)
    return q, dq, ddq


def test_rows_are_generalized_forces_and_the_stance_reaction(walker, rng):
    dyn = StanceDynamics(walker)
    for _ in range(10):
        q, dq, ddq = _random_state(rng)
        tau = dyn.rnea(q, dq, ddq)
        np.testing.assert_allclose(tau[:3], walker.mass_matrix(q) @ ddq + walker.bias(q, dq), atol=1e-9)
        f = walker.contact_force_from_acceleration(q, dq, ddq)
        np.testing.assert_allclose(tau[3:], [f.Fx, f.Fy], atol=1e-9)
        np.testing.assert_allclose(dyn.mass_matrix(q), walker.mass_matrix(q), atol=1e-12)


def test_derivatives_match_finite_differences(walker, rng):
    dyn = StanceDynamics(walker)
    h = 1e-6
    for _ in range(5):
        q, dq, ddq = _random_state(rng)
        D = dyn.derivatives(q, dq, ddq)
        np.testing.assert_allclose(D.tau, dyn.rnea(q, dq, ddq), atol=1e-10)
        for which, jac in ((0, D.d_q), (1, D.d_dq), (2, D.d_ddq)):
            fd = np.zeros((5, 3))
            for j in range(3):
                args_p = [q.copy(), dq.copy(), ddq.copy()]
                args_m = [q.copy(), dq.copy(), ddq.copy()]
                args_p[which][j] += h
                args_m[which][j] -= h
                fd[:, j] = (dyn.rnea(*args_p) - dyn.rnea(*args_m)) / (2 * h)
            np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6)


def test_constrained_torso_zeroes_the_unactuated_row(walker, rng):
    """ddq3 from a^T (M ddq + N + G) = 0 is what the hip torques that produce ddz2 give the torso (eq. 1)."""
    dyn = StanceDynamics(walker)
    a = walker.unactuated_direction
    for _ in range(10):
        q, dq, ddq = _random_state(rng)
        ddq3, F_q, F_dq, F_ddq, full = dyn.constrained_torso(q, dq, ddq[:2], full=True)
        acc = np.array([ddq[0], ddq[1], ddq3])
        assert abs(a @ walker.inverse_dynamics(q, dq, acc)) < 1e-8
        assert ddq3 == pytest.approx(dyn.torso_acceleration(q, dq, ddq[:2]), abs=1e-9)
        # the torques u = rows 0, 1 really produce that acceleration (Pinocchio ABA)
        u = full.tau[:2]
        np.testing.assert_allclose(walker.forward_dynamics(q, dq, u), acc, atol=1e-7)
        np.testing.assert_allclose(F_ddq, a @ walker.mass_matrix(q), atol=1e-9)
        np.testing.assert_allclose(F_q, a @ full.d_q[:3], atol=1e-9)
        np.testing.assert_allclose(F_dq, a @ full.d_dq[:3], atol=1e-9)
